// `rgmt train` on one machine as processes (DESIGN.md section 2): rgmt-coordinator,
// rgmt-learner and N rgmt-actor (the binaries beside `rgmt`), each logging to
// RUN/logs/<name>.log, supervised until the run ends, with a live progress line read from
// RUN/run.db. Who restarts what and when, and what each exit means: docs/reliability.md
// ("Supervision", "No run hangs silently").
//
// Contract: a run gets its own bus identity (a fresh runtime.run_nonce unless one is set), so
// two runs of one config never meet; LaunchLocal returns when every child has exited, with
// the exit code LaunchResult names.
#ifndef RGMT_DEPLOY_LAUNCHER_H_
#define RGMT_DEPLOY_LAUNCHER_H_

#include <atomic>
#include <functional>
#include <string>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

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

#endif  // RGMT_DEPLOY_LAUNCHER_H_
