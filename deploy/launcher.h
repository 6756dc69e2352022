// `rgmt train` on one machine as processes (DESIGN.md section 2): starts rgmt-coordinator,
// rgmt-learner and N rgmt-actor processes (the binaries beside `rgmt`), each logging to
// RUN/logs/<name>.log, and shows a live progress line read from RUN/run.db (iteration,
// samples/s, success rate, rho_bar, lambda_con, actors alive).
//
// Lifetime: the learner ends the run (it publishes STOP; the others exit by themselves). A
// stop request (Ctrl-C) sends SIGTERM to the learner first, which checkpoints and ends the
// run. Supervision: a process that dies (a signal, or an exit other than 0 and 2) is started
// again after runtime.restart_backoff_s x 2^k, up to runtime.max_restarts times each: an
// actor with its id, the learner with --resume from its last checkpoint up to the run's
// target, the coordinator from run.db; each restart is logged and counted in the progress
// line. Exits 2 (bad input) and 3 (a full disk: the learner stopped the run, its last
// checkpoint and run.db intact) are not retried. A run that completes after restarts exits 0. A learner or coordinator that cannot be
// restarted stops everything (exit 1; 2 for bad input at start-up); an actor that cannot is
// reported and the run goes on with the others (the coordinator marks it lost), exit 1.
// Children are in their own process group, get SIGTERM if the launcher dies
// (PR_SET_PDEATHSIG), and the shared-memory files they leave are removed at the end.
//
// Identity: unless runtime.run_nonce is set, the launcher draws one for the run, so its bus
// topics ("rgmt/<run_id>.<nonce>/...") are its own: two runs of one config never meet. A
// coordinator that stops while the learner runs on ends the run with exit 1 after
// runtime.orphaned_learner_timeout_s; no new update for runtime.stall_warning_s is logged.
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
