// The G1 model: loading the MJCF, RAII ownership of mjModel / mjData, MuJoCo's error
// handler, and the robot's constant figures (joint order, effort limits, armature, default
// pose, tracked bodies). Knows nothing of the network.
#ifndef RGMT_COMMON_SIM_MODEL_H_
#define RGMT_COMMON_SIM_MODEL_H_

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <string>

#include "common/util/status.h"

namespace rgmt::sim {

inline constexpr int kNumJoints = 29;       // actuated hinge joints
inline constexpr int kNq = 7 + kNumJoints;  // free joint (pos 3, quat wxyz 4) + joints
inline constexpr int kNv = 6 + kNumJoints;
inline constexpr int kNumTracked = 14;  // tracked bodies of the reward and metrics

// Joint names in the model's (and the motion CSVs') order.
extern const std::array<const char*, kNumJoints> kJointNames;
// Effort limits (N m), armature (kg m^2), default knees-bent pose (rad), same order.
extern const std::array<double, kNumJoints> kEffortLimit;
extern const std::array<double, kNumJoints> kArmature;
extern const std::array<double, kNumJoints> kDefaultPose;
inline constexpr double kDefaultBaseHeight = 0.76;  // m
// Tracked body names (index 0 is the pelvis); the anchor is torso_link.
extern const std::array<const char*, kNumTracked> kTrackedBodies;
inline constexpr const char* kAnchorBody = "torso_link";
// Foot bodies (for contacts and feet slip).
inline constexpr const char* kFootBodies[2] = {"left_ankle_roll_link", "right_ankle_roll_link"};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Installs MuJoCo error / warning handlers that log instead of waiting on stdin. A MuJoCo
// fatal error aborts with a message. Idempotent, thread-safe; LoadModel calls it.
void InstallMujocoHandlers();

// Loads an MJCF file. Errors name the file and MuJoCo's message (kInvalidArgument).
StatusOr<ModelPtr> LoadModel(const std::string& path);

// Loads the shipped G1 model (common/assets/g1_29dof.xml) and checks it is the layout this
// code expects (nq, nv, joint order, tracked bodies); kFailedPrecondition otherwise.
StatusOr<ModelPtr> LoadG1Model();

// Checks that `m` has the G1 layout: nq 36, nv 35, 29 hinge joints named as kJointNames in
// order after the free joint, 29 actuators in the same order, and all tracked bodies.
Status ValidateG1Layout(const mjModel* m);

// Returns a fresh mjData for `m` (never null; aborts on out-of-memory).
DataPtr MakeData(const mjModel* m);

// Body ids of kTrackedBodies in `m`, and of the anchor; m must pass ValidateG1Layout.
std::array<int, kNumTracked> TrackedBodyIds(const mjModel* m);
int AnchorBodyId(const mjModel* m);

// Sets `d` to the default standing pose (base at kDefaultBaseHeight, kDefaultPose), zero
// velocities, and runs mj_forward.
void SetDefaultPose(const mjModel* m, mjData* d);

}  // namespace rgmt::sim

#endif  // RGMT_COMMON_SIM_MODEL_H_
