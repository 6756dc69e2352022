// Evaluation rollouts (Sec. "Evaluation Metrics", "Motion Stratification"): each rollout
// starts at the first frame of a clip and runs with the policy's mean action until the clip
// ends (success) or the root height deviates by more than the threshold (failure), tracking
// MPJPE, d_vel and d_acc against the reference. Runs in parallel over threads, each with
// its own BatchedEnv; deterministic for a fixed seed list whatever the thread count.
#ifndef RGMT_COMMON_EVAL_EVALUATE_H_
#define RGMT_COMMON_EVAL_EVALUATE_H_

#include <memory>
#include <vector>

#include "common/metrics/metrics.h"
#include "common/motion/motion_view.h"
#include "common/nn/policy.h"
#include "common/util/status.h"
#include "proto/config.pb.h"
#include "proto/motion.pb.h"

namespace rgmt::eval {

// The env of every evaluation rollout (rgmt eval, stratify, report, render, the in-run
// evaluation): the run's env whose terminations are the paper's rule alone, a root height
// deviation > eval.failure_height_threshold_m, whatever the training config ends episodes on;
// with eval.training_terminations the training config's extra checks stay on too.
config::EnvConfig EvalEnv(const config::RunConfig& config);

struct EvalOptions {
  config::EnvConfig env;          // termination threshold, control, DR rows
  bool randomize = false;         // domain randomization during the rollouts
  std::vector<uint64_t> seeds;    // one rollout per clip and seed
  int threads = 0;                // 0 = all cores
  bool per_frame_errors = false;  // keep each rollout's per-frame MPJPE (heatmaps)
  // Kinematic replay instead of the policy: the robot is put on the reference every frame
  // (no physics). A check of the evaluation pipeline and of a motion library: 100 % success
  // and zero errors up to float storage.
  bool kinematic_replay = false;

  // The run config's evaluation protocol (Sec. "Evaluation Metrics"): EvalEnv(config),
  // eval.randomization, and seeds 1 .. `num_seeds` (eval.num_seeds when <= 0).
  static EvalOptions FromConfig(const config::RunConfig& config, int num_seeds = 0);
};

// One rollout of one clip.
struct RolloutResult {
  int clip = 0;  // index into the clip list given
  uint64_t seed = 0;
  metrics::RolloutMetrics metrics;
  std::vector<float> frame_mpjpe_mm;  // per frame, when asked
};

// The paper's mean +- std over seeds: each seed's rollouts summarised (metrics::Summarize),
// then mean and std of those summaries.
struct SeedSpread {
  int rollouts = 0;  // over all seeds
  metrics::MeanStd success, mpjpe, dvel, dacc;
};
SeedSpread SummarizeOverSeeds(const std::vector<RolloutResult>& results);

// Rolls out `policy` on every (clip, seed); results ordered clip-major, then by seed.
// Errors: clips shorter than 2 frames, env creation.
StatusOr<std::vector<RolloutResult>> EvaluateClips(
    const nn::Policy& policy, std::shared_ptr<const motion::MotionLibrary> library,
    const std::vector<motion::ClipRef>& clips, const EvalOptions& options);

}  // namespace rgmt::eval

#endif  // RGMT_COMMON_EVAL_EVALUATE_H_
