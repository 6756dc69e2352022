// The learner process's loop (`rgmt-learner`, DESIGN.md section 2): gathers TrajectoryChunks
// into a batch, runs the UpdateEngine's Update (today PpoLearner: PPO, PACE, STAR as the
// variant says), publishes the new PolicyWeights, logs (TensorBoard + CSV + the run database's iterations table),
// evaluates during training (generalist / specialist, every eval.every_updates) and writes
// checkpoints. At the end, or on a stop, it checkpoints and publishes RunControl STOP.
//
// A batch, sync mode: one chunk of the current version from every live actor (an actor is
// live from its heartbeats and chunks, lost after runtime.timing.actor_timeout_s of silence); before
// the first update it also waits, up to 3 x actor_timeout_s, for runtime.num_actors actors.
// A live actor whose chunk has not come runtime.timing.sync_straggler_timeout_s after the batch's
// first is left out of that batch (a warning names it): heartbeats alone never hold a run.
// Async mode: as many chunks as live actors, each at most max_policy_lag versions old;
// older ones are dropped and counted. Chunks enter the storage in actor order.
//
// A run folder holds: config.textproto, run.db (SQLite, written by the coordinator; the
// learner adds iterations), metrics.csv and TensorBoard event files, checkpoints/
// (ckpt_<update>.rgmtw and latest.rgmtw, written atomically).
#ifndef RGMT_LEARNER_LEARNER_SERVICE_H_
#define RGMT_LEARNER_LEARNER_SERVICE_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "common/bus/bus.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

class LearnerRanks;

struct LearnerServiceOptions {
  config::RunConfig config;     // the run (validated)
  std::string run_dir;          // created if missing
  int64_t iterations = -1;      // updates to run now; -1 = up to ppo.max_iterations
  int64_t until = -1;           // >= 0: run up to this update (wins over iterations)
  std::string from_checkpoint;  // Stage II: pi_base (a Stage I checkpoint)
  bool resume = false;          // continue from run_dir/checkpoints/latest.rgmtw if present
  int64_t inspect_update = -1;  // write update N's internals to run_dir/inspect_N.json
  // Benchmarks: count what arrives, never update (measures ingest without the learner's
  // compute; weights stay at their first version).
  bool ingest_only = false;
  double ingest_seconds = 10;  // ingest_only: how long to measure
  // The learner's other MPI ranks (this process is rank 0 of them); nullptr or one rank = none.
  LearnerRanks* ranks = nullptr;
  const std::atomic<bool>* stop = nullptr;           // checked between and inside waits
  std::function<void(const std::string&)> progress;  // one line per update
};

struct IngestStats {
  int64_t chunks = 0, bytes = 0, samples = 0;
  double seconds = 0;
};

class LearnerService {
 public:
  // Checks the options (a Stage II variant needs from_checkpoint or a checkpoint to resume),
  // writes run_dir/config.textproto, opens the endpoints.
  static StatusOr<std::unique_ptr<LearnerService>> Create(const LearnerServiceOptions& options,
                                                          bus::Bus* bus);
  ~LearnerService();

  // Trains until the updates are done or *stop (then a checkpoint) and publishes STOP.
  // Errors: checkpoints, files, the database.
  Status Run();

  // ingest_only: what arrived.
  IngestStats ingest() const;

 private:
  struct Impl;
  struct Phases;  // Run's steps
  explicit LearnerService(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The checkpoint file an update writes (run_dir/checkpoints/ckpt_<update>.rgmtw).
std::string CheckpointPath(const std::string& run_dir, int64_t update);
std::string LatestCheckpointPath(const std::string& run_dir);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_LEARNER_SERVICE_H_
