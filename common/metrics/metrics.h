// The paper's tracking metrics (Sec. "Evaluation Metrics"), per rollout and aggregated:
// success (no failure before the reference ends), root-relative MPJPE (mm) over the tracked
// bodies, d_vel (mm/frame) and d_acc (mm/frame^2) from the first and second differences of
// the tracked bodies' world positions (as PHC computes them). Body 0 is the root (pelvis).
#ifndef RGMT_COMMON_METRICS_METRICS_H_
#define RGMT_COMMON_METRICS_METRICS_H_

#include <span>
#include <string>
#include <vector>

namespace rgmt::metrics {

// Metrics of one rollout.
struct RolloutMetrics {
  bool success = false;
  int frames = 0;       // frames compared
  double mpjpe_mm = 0;  // mean over frames and bodies
  double dvel_mm = 0;   // mm/frame, mean over frames >= 1 and bodies
  double dacc_mm = 0;   // mm/frame^2, mean over frames >= 2 and bodies
};

// Accumulates one rollout frame by frame. Positions are num_bodies x 3 (row per body, m).
class RolloutTracker {
 public:
  explicit RolloutTracker(int num_bodies);
  // Adds one frame of robot and reference body positions (world, metres). CHECKs sizes.
  void AddFrame(std::span<const double> robot_pos, std::span<const double> ref_pos);
  // The metrics so far, with `success` as given.
  RolloutMetrics Finish(bool success) const;
  void Reset();
  int frames() const { return frames_; }
  // Root-relative MPJPE (mm) of the last added frame (for per-frame heatmaps).
  double last_frame_mpjpe_mm() const { return last_mpjpe_mm_; }

 private:
  int num_bodies_;
  int frames_ = 0;
  double sum_mpjpe_ = 0, sum_vel_ = 0, sum_acc_ = 0;
  int n_vel_ = 0, n_acc_ = 0;
  double last_mpjpe_mm_ = 0;
  std::vector<double> prev_err_;  // robot - ref world positions per body, last frame
  std::vector<double> prev_vel_err_;
};

// Mean and standard deviation (population, over seeds) of a metric.
struct MeanStd {
  double mean = 0;
  double std = 0;
};

// Aggregate of many rollouts: success rate (%) and the three errors.
struct Summary {
  int rollouts = 0;
  double success_rate = 0;  // percent
  double mpjpe_mm = 0;
  double dvel_mm = 0;
  double dacc_mm = 0;
};

// Summary over rollouts: errors are frame-weighted means over all rollouts (failed rollouts
// contribute the frames they tracked).
Summary Summarize(std::span<const RolloutMetrics> rollouts);

// Mean +- std of a per-seed value.
MeanStd MeanAndStd(std::span<const double> values);

}  // namespace rgmt::metrics

#endif  // RGMT_COMMON_METRICS_METRICS_H_
