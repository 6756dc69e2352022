// The actor process's loop (`rgmt-actor`, DESIGN.md section 2): E environments of fixed
// roles (acquisition / consolidation, split by the run's xi), the current policy for
// inference, and the bus. Per horizon it publishes one TrajectoryChunk (to the learner) and
// one EpisodeReport (to the coordinator); a heartbeat thread announces it meanwhile.
//
// Policy lag: sync mode (runtime.sync) collects every horizon with new weights: after a
// chunk it waits for the learner's next PolicyWeights (another version, or the same version
// from a restarted learner), and, when it has acquisition envs, for the SamplingTable that
// folds in the previous version's episodes (up to runtime.timing.actor_timeout_s, then it goes on
// with the newest table and says so). Async mode takes whatever weights and table are newest
// and never waits; the learner drops chunks older than max_policy_lag.
//
// Seeds: env RNG streams from (run seed + 1000003 * first weights version, actor_id * E + e),
// so one actor in sync mode collects what the in-process trainer's worker 0 collects.
#ifndef RGMT_ACTOR_ACTOR_SERVICE_H_
#define RGMT_ACTOR_ACTOR_SERVICE_H_

#include <atomic>
#include <memory>
#include <string>

#include "actor/rollout_worker.h"
#include "common/bus/bus.h"
#include "common/util/status.h"
#include "proto/config.pb.h"
#include "proto/messages.pb.h"

namespace rgmt::actor {

struct ActorOptions {
  config::RunConfig config;  // the run (validated)
  int actor_id = 0;          // unique in the run, >= 0
  // Restarted into a running run (rgmt train and rgmt node pass --rejoin to a restart): a
  // learner and a coordinator not found within runtime.timing.peer_lost_s are gone (the run ended
  // or failed meanwhile): exit 5 instead of waiting runtime.timing.peer_wait_s for a fresh start.
  bool rejoin = false;
  const std::atomic<bool>* stop = nullptr;  // checked between and inside waits
};

// What an actor did, for tests and logs.
struct ActorCounters {
  int64_t chunks = 0;             // chunks published
  int64_t weights_installed = 0;  // weight updates taken
  int64_t tables_installed = 0;
  int64_t table_waits_timed_out = 0;  // sync: went on with an older table
  int64_t refused = 0;                // messages refused (all topics)
  int64_t last_version = -1;          // weights version of the last chunk
};

class ActorService {
 public:
  // Loads the motions and opens the bus endpoints. Errors: motions, config, bus.
  static StatusOr<std::unique_ptr<ActorService>> Create(const ActorOptions& options, bus::Bus* bus);
  ~ActorService();

  // Runs until the learner says STOP, *stop turns true (both: OkStatus) or an error.
  Status Run();

  ActorCounters counters() const;

 private:
  struct Impl;
  struct Loop;  // Run's steps
  explicit ActorService(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Writes `trajectory` into `chunk` (everything but the header), reusing its buffers.
void PackTrajectory(const Trajectory& trajectory, int actor_id, int env_offset,
                    int64_t sampling_version, wire::TrajectoryChunk* chunk);

}  // namespace rgmt::actor

#endif  // RGMT_ACTOR_ACTOR_SERVICE_H_
