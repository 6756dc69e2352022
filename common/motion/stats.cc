#include "common/motion/stats.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/sim/model.h"
#include "common/util/status.h"

namespace rgmt::motion {
namespace {

int TrackedIndex(const char* name) {
  for (int b = 0; b < sim::kNumTracked; ++b) {
    if (std::strcmp(sim::kTrackedBodies[b], name) == 0) return b;
  }
  RGMT_CHECK(false) << name << " is not a tracked body";
  return -1;
}

double Norm3(const float* v) {
  return std::sqrt(double{v[0]} * v[0] + double{v[1]} * v[1] + double{v[2]} * v[2]);
}

}  // namespace

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - lo) * (values[hi] - values[lo]);
}

ClipStats ComputeClipStats(const MotionView& motion, int clip, double airborne_height_m) {
  static const int left = TrackedIndex(sim::kFootBodies[0]);
  static const int right = TrackedIndex(sim::kFootBodies[1]);
  const Clip& c = motion.clip(clip);
  ClipStats s;
  s.motion = motion.name();
  s.source = motion.source();
  s.clip = clip;
  s.start_frame = c.start_frame();
  s.num_frames = c.num_frames();
  s.duration_s = c.num_frames() / motion.fps();
  std::vector<double> lin;
  std::vector<double> ang;
  std::vector<double> joint;
  std::vector<double> low_foot;  // the lower foot's height per frame (m)
  lin.reserve(c.num_frames());
  ang.reserve(c.num_frames());
  joint.reserve(c.num_frames());
  low_foot.reserve(c.num_frames());
  for (int i = c.start_frame(); i < c.start_frame() + c.num_frames(); ++i) {
    lin.push_back(Norm3(motion.root_lin_vel(i)));
    ang.push_back(Norm3(motion.root_ang_vel(i)));
    const float* jv = motion.joint_vel(i);
    double peak = 0;
    for (int j = 0; j < sim::kNumJoints; ++j) peak = std::max(peak, double{std::abs(jv[j])});
    joint.push_back(peak);
    low_foot.push_back(std::min(motion.body_pos(i, left)[2], motion.body_pos(i, right)[2]));
  }
  s.root_lin_speed_peak = *std::max_element(lin.begin(), lin.end());
  s.root_ang_speed_peak = *std::max_element(ang.begin(), ang.end());
  s.joint_speed_peak = *std::max_element(joint.begin(), joint.end());
  s.root_lin_speed_p99 = Percentile(lin, 99);
  s.root_ang_speed_p99 = Percentile(ang, 99);
  s.joint_speed_p99 = Percentile(joint, 99);
  const double ground = *std::min_element(low_foot.begin(), low_foot.end());
  const int airborne = static_cast<int>(std::count_if(
      low_foot.begin(), low_foot.end(), [&](double z) { return z > ground + airborne_height_m; }));
  s.airborne_ratio = static_cast<double>(airborne) / c.num_frames();
  return s;
}

std::vector<ClipStats> ComputeLibraryStats(const MotionLibrary& library, double airborne_height_m) {
  std::vector<ClipStats> out;
  for (const Motion& m : library.motions()) {
    const MotionView view(m);
    for (int c = 0; c < view.num_clips(); ++c) {
      out.push_back(ComputeClipStats(view, c, airborne_height_m));
    }
  }
  return out;
}

}  // namespace rgmt::motion
