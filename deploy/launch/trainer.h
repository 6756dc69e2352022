// The in-process trainer (`rgmt train --in-process`): the coordinator, the learner and
// runtime.num_actors actors (0: one per core) as threads of one process, connected by an
// in-memory bus. It is wiring, not a second implementation: the same ActorService,
// LearnerService and CoordinatorService the rgmt-actor / rgmt-learner / rgmt-coordinator
// processes run, over the same messages, so a DDS run with the same seeds and one actor
// gives the same weights.
//
// A run folder holds: config.textproto (the effective run config), run.db (SQLite: runs,
// motions, clips, bins, iterations), metrics.csv and TensorBoard event files, checkpoints/
// (ckpt_<update>.rgmtw and latest.rgmtw, written atomically).
#ifndef RGMT_DEPLOY_LAUNCH_TRAINER_H_
#define RGMT_DEPLOY_LAUNCH_TRAINER_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/util/status.h"
#include "learner/learner_service.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

struct TrainOptions {
  config::RunConfig config;                 // the whole run (validated)
  std::string run_dir;                      // created if missing
  int64_t iterations = -1;                  // updates to run; -1 = ppo.max_iterations
  std::string from_checkpoint;              // Stage II: pi_base (a Stage I checkpoint)
  bool resume = false;                      // continue from run_dir/checkpoints/latest.rgmtw
  int64_t inspect_update = -1;              // write update N's internals to run_dir/inspect_N.json
  const std::atomic<bool>* stop = nullptr;  // checked between updates
  std::function<void(const std::string&)> progress;  // one line per update
};

// Runs the training; returns when the updates are done or *stop became true (after writing
// a checkpoint). Errors: config, files, checkpoints, motions.
Status TrainInProcess(const TrainOptions& options);

// runtime.num_actors, or one per core when it is 0.
int ResolveNumActors(const config::RuntimeConfig& runtime);

// The checkpoint files a run writes (run_dir/checkpoints/ckpt_<update>.rgmtw, latest.rgmtw).
using learner::CheckpointPath;
using learner::LatestCheckpointPath;

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_LAUNCH_TRAINER_H_
