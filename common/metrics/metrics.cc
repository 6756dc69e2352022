#include "common/metrics/metrics.h"

#include <algorithm>
#include <cmath>

#include "common/util/status.h"

namespace rgmt::metrics {

RolloutTracker::RolloutTracker(int num_bodies) : num_bodies_(num_bodies) {
  RGMT_CHECK(num_bodies >= 1) << num_bodies;
  Reset();
}

void RolloutTracker::Reset() {
  frames_ = 0;
  sum_mpjpe_ = sum_vel_ = sum_acc_ = 0;
  n_vel_ = n_acc_ = 0;
  last_mpjpe_mm_ = 0;
  prev_err_.assign(3 * num_bodies_, 0.0);
  prev_vel_err_.assign(3 * num_bodies_, 0.0);
}

void RolloutTracker::AddFrame(std::span<const double> robot_pos, std::span<const double> ref_pos) {
  const size_t n = 3 * static_cast<size_t>(num_bodies_);
  RGMT_CHECK(robot_pos.size() == n && ref_pos.size() == n)
      << "sizes " << robot_pos.size() << ", " << ref_pos.size() << " != " << n;
  double mpjpe = 0;
  for (int b = 0; b < num_bodies_; ++b) {
    double sq = 0;
    for (int k = 0; k < 3; ++k) {
      const double rel_robot = robot_pos[3 * b + k] - robot_pos[k];
      const double rel_ref = ref_pos[3 * b + k] - ref_pos[k];
      sq += (rel_robot - rel_ref) * (rel_robot - rel_ref);
    }
    mpjpe += std::sqrt(sq);
  }
  last_mpjpe_mm_ = 1000.0 * mpjpe / num_bodies_;
  sum_mpjpe_ += last_mpjpe_mm_;
  // err = robot - ref (world): d_vel = |delta err|, d_acc = |delta^2 err|.
  std::vector<double> err(n);
  for (size_t i = 0; i < n; ++i) err[i] = robot_pos[i] - ref_pos[i];
  if (frames_ >= 1) {
    double v = 0, a = 0;
    for (int b = 0; b < num_bodies_; ++b) {
      double sv = 0, sa = 0;
      for (int k = 0; k < 3; ++k) {
        const size_t i = 3 * b + k;
        const double dv = err[i] - prev_err_[i];
        sv += dv * dv;
        if (frames_ >= 2) {
          const double da = dv - prev_vel_err_[i];
          sa += da * da;
        }
      }
      v += std::sqrt(sv);
      a += std::sqrt(sa);
    }
    sum_vel_ += 1000.0 * v / num_bodies_;
    ++n_vel_;
    if (frames_ >= 2) {
      sum_acc_ += 1000.0 * a / num_bodies_;
      ++n_acc_;
    }
    for (size_t i = 0; i < n; ++i) prev_vel_err_[i] = err[i] - prev_err_[i];
  }
  prev_err_ = err;
  ++frames_;
}

RolloutMetrics RolloutTracker::Finish(bool success) const {
  RolloutMetrics m;
  m.success = success;
  m.frames = frames_;
  m.mpjpe_mm = frames_ ? sum_mpjpe_ / frames_ : 0;
  m.dvel_mm = n_vel_ ? sum_vel_ / n_vel_ : 0;
  m.dacc_mm = n_acc_ ? sum_acc_ / n_acc_ : 0;
  return m;
}

Summary Summarize(std::span<const RolloutMetrics> rollouts) {
  Summary s;
  s.rollouts = static_cast<int>(rollouts.size());
  double frames = 0, vel_frames = 0, acc_frames = 0, ok = 0;
  for (const RolloutMetrics& r : rollouts) {
    ok += r.success ? 1 : 0;
    s.mpjpe_mm += r.mpjpe_mm * r.frames;
    frames += r.frames;
    const double nv = std::max(0, r.frames - 1), na = std::max(0, r.frames - 2);
    s.dvel_mm += r.dvel_mm * nv;
    s.dacc_mm += r.dacc_mm * na;
    vel_frames += nv;
    acc_frames += na;
  }
  if (s.rollouts) s.success_rate = 100.0 * ok / s.rollouts;
  if (frames > 0) s.mpjpe_mm /= frames;
  if (vel_frames > 0) s.dvel_mm /= vel_frames;
  if (acc_frames > 0) s.dacc_mm /= acc_frames;
  return s;
}

MeanStd MeanAndStd(std::span<const double> values) {
  MeanStd r;
  if (values.empty()) return r;
  for (double v : values) r.mean += v;
  r.mean /= values.size();
  for (double v : values) r.std += (v - r.mean) * (v - r.mean);
  r.std = std::sqrt(r.std / values.size());
  return r;
}

}  // namespace rgmt::metrics
