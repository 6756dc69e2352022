// One typed struct per table of the run database (DESIGN.md section 7). Times are unix
// seconds (double); a std::optional field is a nullable column (NULL when not applicable).
#ifndef RGMT_COMMON_STORE_ROWS_H_
#define RGMT_COMMON_STORE_ROWS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "common/util/status.h"

namespace rgmt::store {

// The stratification set of a clip (Sec. "Motion Stratification").
enum class ClipSet { kUnassigned, kMastered, kChallenging };

// Liveness of an actor as the coordinator sees it.
enum class ActorState { kAlive, kLost, kStopped };

// "unassigned", "mastered", "challenging".
const char* ClipSetName(ClipSet set);
// Parses a ClipSetName; kInvalidArgument naming the value and the allowed names.
StatusOr<ClipSet> ParseClipSet(std::string_view name);
// "alive", "lost", "stopped".
const char* ActorStateName(ActorState state);
// Parses an ActorStateName; kInvalidArgument naming the value and the allowed names.
StatusOr<ActorState> ParseActorState(std::string_view name);

// runs: one row per run (a resumed run keeps its row).
struct RunRow {
  std::string run_id;   // primary key; also the DDS topic suffix
  double created = 0;   // unix time, s
  std::string config;   // the full run config, protobuf text format
  int stage = 0;        // 1 or 2 (proto Stage)
  std::string variant;  // proto Variant name, e.g. "STAGE1"
  bool operator==(const RunRow&) const = default;
};

// motions: the motion library, one row per motion.
struct MotionRow {
  int64_t id = 0;      // primary key: index in the motion library
  std::string name;    // unique
  std::string source;  // where it came from (file or data set)
  double fps = 0;      // frames per second, Hz
  int64_t frames = 0;  // number of frames
  bool operator==(const MotionRow&) const = default;
};

// clips: motions cut into clips of at most max_clip_s, with their stratification.
struct ClipRow {
  int64_t id = 0;                                   // primary key
  int64_t motion_id = 0;                            // motions.id
  int clip_index = 0;                               // index within the motion (unique per motion)
  int64_t start_frame = 0;                          // first frame in the motion
  int64_t frames = 0;                               // length in frames
  ClipSet set = ClipSet::kUnassigned;               // column clip_set
  std::optional<double> completion_rate;            // fraction of rollouts completed, [0, 1]
  std::optional<int64_t> evaluated_policy_version;  // policy that stratified it
  std::string role;                                 // "acquisition", "consolidation" or ""
  bool operator==(const ClipRow&) const = default;
};

// bins: the adaptive-sampling bins of each clip, per role.
struct BinRow {
  int64_t clip_id = 0;     // clips.id; key (role, clip_id, bin_index)
  int bin_index = 0;       // index within the clip
  int64_t global_bin = 0;  // index in the role's sampling table
  std::string role;        // "acquisition" or "consolidation"
  double ema = 0;          // failure-rate EMA
  int64_t visits = 0;      // episodes started in this bin
  int64_t failures = 0;    // episodes that failed in this bin
  double probability = 0;  // sampling probability in the last published table
  double updated = 0;      // unix time, s
  bool operator==(const BinRow&) const = default;
};

// actors: every actor process seen by the coordinator.
struct ActorRow {
  std::string actor_id;                   // primary key, e.g. "node3-4711"
  std::string host;                       // hostname
  int64_t pid = 0;                        // process id on host
  std::string role_summary;               // e.g. "acquisition:26 consolidation:6"
  int envs = 0;                           // environments held
  double first_seen = 0;                  // unix time, s
  double last_heartbeat = 0;              // unix time, s
  ActorState state = ActorState::kAlive;  // liveness
  int64_t policy_version = 0;             // version of the weights it runs
  bool operator==(const ActorRow&) const = default;
};

// iterations: one row per learner update. Stage II (PACE, STAR) and evaluation columns are
// NULL where not applicable.
struct IterationRow {
  int64_t iteration = 0;     // primary key
  double wall_time = 0;      // unix time the update finished, s
  int64_t samples = 0;       // environment steps consumed by this update
  double samples_per_s = 0;  // throughput, steps/s
  double policy_loss = 0;
  double value_loss = 0;
  double entropy = 0;
  double kl = 0;             // approximate KL(old || new)
  double lr = 0;             // learning rate used
  double clip_fraction = 0;  // fraction of samples with a clipped ratio
  double explained_variance = 0;
  std::optional<double> mean_episode_length;  // steps; NULL when no episode ended
  std::optional<double> mean_return;
  std::optional<double> success_rate;            // [0, 1]
  std::optional<double> rho;                     // PACE progress
  std::optional<double> rho_bar;                 // smoothed progress
  std::optional<double> lambda_con;              // consolidation weight
  std::optional<double> l_con;                   // consolidation (action-matching) loss
  std::optional<int64_t> acquisition_samples;    // steps from acquisition envs
  std::optional<int64_t> consolidation_samples;  // steps from consolidation envs
  std::optional<double> generalist_success;      // evaluation: pi_base success rate
  std::optional<double> specialist_success;      // evaluation: pi_aug success rate
  std::optional<double> generalist_mpjpe;        // evaluation, mm
  std::optional<double> specialist_mpjpe;        // evaluation, mm
  bool operator==(const IterationRow&) const = default;
};

}  // namespace rgmt::store

#endif  // RGMT_COMMON_STORE_ROWS_H_
