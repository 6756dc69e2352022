// Kinematic statistics of motion clips: the axes of the paper's kinematic distribution
// figure (Sec. "Motion Stratification": per-motion 99th-percentile root and joint dynamics
// and the airborne ratio). Definitions in docs/motions.md.
#ifndef RGMT_COMMON_MOTION_STATS_H_
#define RGMT_COMMON_MOTION_STATS_H_

#include <string>
#include <vector>

#include "common/motion/motion_view.h"
#include "proto/motion.pb.h"

namespace rgmt::motion {

struct ClipStats {
  std::string motion;   // motion name
  std::string source;   // motion source tag
  int clip = 0;         // clip index within the motion
  int start_frame = 0;  // first frame in the motion
  int num_frames = 0;
  double duration_s = 0;           // num_frames / fps
  double root_lin_speed_peak = 0;  // max over frames of |root linear velocity| (m/s)
  double root_lin_speed_p99 = 0;   // its 99th percentile over frames (m/s)
  double root_ang_speed_peak = 0;  // max over frames of |root angular velocity| (rad/s)
  double root_ang_speed_p99 = 0;
  double joint_speed_peak = 0;  // max over frames of max_j |qdot_j| (rad/s)
  double joint_speed_p99 = 0;   // 99th percentile over frames of max_j |qdot_j| (rad/s)
  double airborne_ratio = 0;    // fraction of frames with both feet above ground + h
};

// The p-th percentile (0..100) of `values` with linear interpolation between order
// statistics (numpy's default); 0 for an empty vector. Sorts a copy.
double Percentile(std::vector<double> values, double p);

// Statistics of clip `clip` of `motion`. A frame is airborne when both feet
// (left/right_ankle_roll_link origins) are more than airborne_height_m above the clip's
// ground level, the lowest foot height over the clip.
ClipStats ComputeClipStats(const MotionView& motion, int clip, double airborne_height_m);

// ComputeClipStats of every clip of every motion, in library order.
std::vector<ClipStats> ComputeLibraryStats(const MotionLibrary& library, double airborne_height_m);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_STATS_H_
