// Building the actor and critic observations of common/env/layout.h. The same functions
// serve training (BatchedEnv) and deployment (deploy/), so the deployed policy sees exactly
// the observations it was trained on.
#ifndef RGMT_COMMON_ENV_OBSERVATION_H_
#define RGMT_COMMON_ENV_OBSERVATION_H_

#include <mujoco/mujoco.h>

#include <vector>

#include "common/env/layout.h"

namespace rgmt::env {

// o_prop (64) of the robot in `d`: gravity and angular velocity in the pelvis frame, joint
// angles relative to the default pose as the encoders read them (true angle + zero_offset,
// 29 values or null), joint velocities. Needs qpos / qvel only.
void ComputeProp(const mjData* d, const double* zero_offset, float* out);

// One reference token (38) from a reference root orientation (wxyz), root linear and angular
// velocity in the WORLD frame, and the 29 joint angles.
void ComputeRefToken(const double root_quat[4], const double lin_vel_w[3],
                     const double ang_vel_w[3], const double* joint_pos, float* out);

// H frames of o_prop and of previous actions, oldest first (fixed storage, no allocation).
class ObservationHistory {
 public:
  explicit ObservationHistory(int history);
  // Fills every slot with `prop` and zero actions (episode start).
  void Reset(const float* prop);
  // Appends the newest o_prop and the action that led to it (a_{t-1}).
  void Push(const float* prop, const float* prev_action);
  // Writes o_prop history (H*64) then action history (H*29) to `out`.
  void Write(float* out) const;
  const float* current_prop() const { return prop_.data() + (history_ - 1) * kPropDim; }
  const float* last_action() const { return action_.data() + (history_ - 1) * kActionDim; }
  int history() const { return history_; }

 private:
  int history_;
  std::vector<float> prop_;    // H x 64, oldest first
  std::vector<float> action_;  // H x 29, oldest first
};

// Rotation of vector v (world) into the frame of unit quaternion q (wxyz): R(q)^T v.
void RotateIntoFrame(const double q[4], const double v[3], double out[3]);
// The first two columns of R(q) (6 values), a continuous orientation encoding.
void QuatToSixD(const double q[4], float out[6]);

}  // namespace rgmt::env

#endif  // RGMT_COMMON_ENV_OBSERVATION_H_
