// The project's own G1 motions (common/assets/motions/*.csv), generated kinematically around
// the default pose at 50 Hz so tests and the demo never need outside data:
//   stand (4 s), squat (4 s), walk_in_place (6 s), arm_swing (4 s), small_jump (3 s).
// Feet stay planted on the ground level (the foot height of the default pose) except where
// a motion lifts them: the sagittal leg joints (hip pitch, knee, ankle pitch) are solved per
// frame by damped Newton on MuJoCo forward kinematics, keeping each sole at its default pitch.
#ifndef RGMT_COMMON_MOTION_SYNTHETIC_H_
#define RGMT_COMMON_MOTION_SYNTHETIC_H_

#include <mujoco/mujoco.h>

#include <string>
#include <vector>

#include "common/motion/csv_reader.h"
#include "common/util/status.h"

namespace rgmt::motion {

inline constexpr double kSyntheticFps = 50.0;
inline constexpr const char* kSyntheticSource = "synthetic";

struct SyntheticMotion {
  std::string name;  // file stem: "squat" -> squat.csv
  CsvMotion frames;  // CSV layout (quat x y z w), kSyntheticFps
};

// Generates the shipped motions with model `m` (must pass sim::ValidateG1Layout).
// kInternal if a leg pose cannot be solved or a joint leaves its range (a generator bug).
StatusOr<std::vector<SyntheticMotion>> GenerateShippedMotions(const mjModel* m);

// Writes each motion to dir/NAME.csv atomically (creating dir); returns the paths written.
StatusOr<std::vector<std::string>> WriteSyntheticMotions(
    const std::vector<SyntheticMotion>& motions, const std::string& dir);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_SYNTHETIC_H_
