#include "common/env/observation.h"

#include <algorithm>
#include <cstring>

#include "common/sim/model.h"
#include "common/util/status.h"

namespace rgmt::env {

void RotateIntoFrame(const double q[4], const double v[3], double out[3]) {
  double inv[4];
  mju_negQuat(inv, q);
  mju_rotVecQuat(out, v, inv);
}

void QuatToSixD(const double q[4], float out[6]) {
  double mat[9];
  mju_quat2Mat(mat, q);  // row-major
  for (int r = 0; r < 3; ++r) {
    out[r] = static_cast<float>(mat[3 * r + 0]);
    out[3 + r] = static_cast<float>(mat[3 * r + 1]);
  }
}

void ComputeProp(const mjData* d, const double* zero_offset, float* out) {
  const double* quat = d->qpos + 3;
  const double gravity[3] = {0, 0, -1};
  double g[3];
  RotateIntoFrame(quat, gravity, g);
  for (int k = 0; k < 3; ++k) {
    out[kPropGravity + k] = static_cast<float>(g[k]);
    out[kPropAngVel + k] = static_cast<float>(d->qvel[3 + k]);  // free joint: body frame
  }
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double q = d->qpos[7 + j] + (zero_offset ? zero_offset[j] : 0.0);
    out[kPropJointPos + j] = static_cast<float>(q - sim::kDefaultPose[j]);
    out[kPropJointVel + j] = static_cast<float>(d->qvel[6 + j]);
  }
}

void ComputeRefToken(const double root_quat[4], const double lin_vel_w[3],
                     const double ang_vel_w[3], const double* joint_pos, float* out) {
  const double gravity[3] = {0, 0, -1};
  double v[3], w[3], g[3];
  RotateIntoFrame(root_quat, lin_vel_w, v);
  RotateIntoFrame(root_quat, ang_vel_w, w);
  RotateIntoFrame(root_quat, gravity, g);
  for (int k = 0; k < 3; ++k) {
    out[kTokenLinVel + k] = static_cast<float>(v[k]);
    out[kTokenAngVel + k] = static_cast<float>(w[k]);
    out[kTokenGravity + k] = static_cast<float>(g[k]);
  }
  for (int j = 0; j < sim::kNumJoints; ++j)
    out[kTokenJointPos + j] = static_cast<float>(joint_pos[j]);
}

ObservationHistory::ObservationHistory(int history)
    : history_(history), prop_(history * kPropDim, 0.f), action_(history * kActionDim, 0.f) {
  RGMT_CHECK(history >= 1) << history;
}

void ObservationHistory::Reset(const float* prop) {
  for (int h = 0; h < history_; ++h)
    std::memcpy(prop_.data() + h * kPropDim, prop, kPropDim * sizeof(float));
  std::fill(action_.begin(), action_.end(), 0.f);
}

void ObservationHistory::Push(const float* prop, const float* prev_action) {
  std::memmove(prop_.data(), prop_.data() + kPropDim, (history_ - 1) * kPropDim * sizeof(float));
  std::memmove(action_.data(), action_.data() + kActionDim,
               (history_ - 1) * kActionDim * sizeof(float));
  std::memcpy(prop_.data() + (history_ - 1) * kPropDim, prop, kPropDim * sizeof(float));
  std::memcpy(action_.data() + (history_ - 1) * kActionDim, prev_action,
              kActionDim * sizeof(float));
}

void ObservationHistory::Write(float* out) const {
  std::memcpy(out, prop_.data(), prop_.size() * sizeof(float));
  std::memcpy(out + prop_.size(), action_.data(), action_.size() * sizeof(float));
}

}  // namespace rgmt::env
