// `rgmt train` on one machine as processes (DESIGN.md section 2): rgmt-coordinator,
// rgmt-learner and N rgmt-actor (the binaries beside `rgmt`), each logging to
// RUN/logs/<name>.log, supervised until the run ends, with a live progress line read from
// RUN/run.db. Who restarts what and when, and what each exit means: docs/reliability.md
// ("Supervision", "No run hangs silently").
//
// Contract: a run gets its own bus identity (a fresh runtime.run_nonce unless one is set), so
// two runs of one config never meet; LaunchLocal returns when every child has exited, with
// the exit code LaunchResult names.
#ifndef RGMT_DEPLOY_LAUNCH_LAUNCHER_H_
#define RGMT_DEPLOY_LAUNCH_LAUNCHER_H_

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

// The run's processes that this machine runs: all of them (`rgmt train`), or one cluster
// node's share (`rgmt node`, deploy/launch/node.h). Both go through the one LocalRun supervision.
struct NodeShare {
  bool head = true;              // the coordinator and the learner (and a discovery server below)
  int first_actor = 0;           // the ids of the actors here: first_actor .. + num_actors - 1
  int num_actors = -1;           // -1: every actor of the run (runtime.num_actors)
  std::string actor_log_suffix;  // "_<host>": RUN/logs/actor_<id><suffix>.log
  // A command started as a child on the head before the others (the Fast DDS Discovery
  // Server of runtime.bus.discovery_server), stopped when the run ends; empty: none.
  std::vector<std::string> discovery_server;
  // The command the learner runs under (srun --overlap ... for a learner on several nodes);
  // empty: --learner-ranks decides (mpirun on this machine, or none).
  std::vector<std::string> learner_wrapper;
  std::string config_name = "config.textproto";  // the concrete config, in RUN/
  // Draw a runtime.run_nonce when the config has none. A node must not: every node of a job
  // has to share one (rgmt.sbatch draws it).
  bool draw_nonce = true;
};

struct LaunchOptions {
  config::RunConfig config;  // the run (validated); runtime.num_actors is set from num_actors
  std::string run_dir;
  int num_actors = 0;           // 0: one per core
  int64_t iterations = -1;      // as rgmt-learner --iterations
  std::string from_checkpoint;  // Stage II pi_base
  bool resume = false;
  int64_t inspect_update = -1;
  // > 1: rgmt-learner runs as this many MPI ranks on this machine (learner/learner_ranks.h).
  int learner_ranks = 1;
  std::string bin_dir;  // where the process binaries are; "" = beside this executable
  NodeShare share;
  const std::atomic<bool>* stop = nullptr;
  // The progress line (redrawn in place on a terminal, one line per update otherwise).
  std::function<void(const std::string& line, bool final)> progress;
};

struct LaunchResult {
  int exit_code =
      0;  // 0 done; 1 a process died or failed; 2 bad input at start-up; 3 disk full; 4 no progress
  int64_t last_iteration = 0;  // from run.db
  int actors_died = 0;
  int restarts = 0;     // processes started again after dying
  std::string message;  // what went wrong, for stderr
};

// Runs the whole training; returns when every child has exited.
LaunchResult LaunchLocal(const LaunchOptions& options);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_LAUNCH_LAUNCHER_H_
