#include "common/env/reward.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace rgmt::env {
namespace {

// Rotation angle between unit quaternions, from the relative quaternion a^-1 b with atan2
// (accurate near zero, unlike acos of the dot product).
double QuatAngle(const double a[4], const double b[4]) {
  double inv[4], rel[4];
  mju_negQuat(inv, a);
  mju_mulQuat(rel, inv, b);
  const double v = std::sqrt(rel[1] * rel[1] + rel[2] * rel[2] + rel[3] * rel[3]);
  return 2.0 * std::atan2(v, std::fabs(rel[0]));
}

double Sq3(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}

// Yaw-only part of unit quaternion q (wxyz).
void YawQuat(const double q[4], double out[4]) {
  const double yaw = std::atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
  out[0] = std::cos(yaw / 2);
  out[1] = 0;
  out[2] = 0;
  out[3] = std::sin(yaw / 2);
}

}  // namespace

const char* RewardTermName(int term) {
  static const char* kNames[kNumRewardTerms] = {
      "anchor_ori", "body_pos", "body_ori", "body_lin_vel", "body_ang_vel",
      "action_rate", "joint_limit", "undesired_contacts", "feet_slip"};
  return term >= 0 && term < kNumRewardTerms ? kNames[term] : "?";
}

int AnchorIndex() {
  static const int kIndex = [] {
    for (int i = 0; i < sim::kNumTracked; ++i) {
      if (std::strcmp(sim::kTrackedBodies[i], sim::kAnchorBody) == 0) return i;
    }
    return 0;
  }();
  return kIndex;
}

void RelativeReference(const BodyState& robot, const BodyState& ref, BodyState* rel) {
  const int a = AnchorIndex();
  double inv_ref[4], delta[4], yaw[4];
  mju_negQuat(inv_ref, ref.quat[a].data());
  mju_mulQuat(delta, robot.quat[a].data(), inv_ref);
  YawQuat(delta, yaw);
  const double origin[3] = {robot.pos[a][0], robot.pos[a][1], ref.pos[a][2]};
  for (int b = 0; b < sim::kNumTracked; ++b) {
    double d[3] = {ref.pos[b][0] - ref.pos[a][0], ref.pos[b][1] - ref.pos[a][1], ref.pos[b][2] - ref.pos[a][2]};
    double r[3];
    mju_rotVecQuat(r, d, yaw);
    for (int k = 0; k < 3; ++k) rel->pos[b][k] = origin[k] + r[k];
    mju_mulQuat(rel->quat[b].data(), yaw, ref.quat[b].data());
    rel->lin_vel[b] = ref.lin_vel[b];
    rel->ang_vel[b] = ref.ang_vel[b];
  }
}

void ComputeRewardTerms(const RewardInputs& in, const config::RewardConfig& cfg, double* terms) {
  const BodyState& robot = *in.robot;
  const BodyState& ref = *in.ref;
  BodyState rel;
  RelativeReference(robot, ref, &rel);
  const int a = AnchorIndex();
  const double n = sim::kNumTracked;
  auto track = [](double err_sq, double sigma) { return std::exp(-err_sq / (sigma * sigma)); };

  const double anchor = QuatAngle(robot.quat[a].data(), ref.quat[a].data());
  double pos = 0, ori = 0, lin = 0, ang = 0;
  for (int b = 0; b < sim::kNumTracked; ++b) {
    pos += Sq3(robot.pos[b], rel.pos[b]);
    const double angle = QuatAngle(robot.quat[b].data(), rel.quat[b].data());
    ori += angle * angle;
    lin += Sq3(robot.lin_vel[b], ref.lin_vel[b]);
    ang += Sq3(robot.ang_vel[b], ref.ang_vel[b]);
  }
  terms[kAnchorOrientation] = track(anchor * anchor, cfg.anchor_orientation_sigma());
  terms[kBodyPosition] = track(pos / n, cfg.body_position_sigma());
  terms[kBodyOrientation] = track(ori / n, cfg.body_orientation_sigma());
  terms[kBodyLinearVelocity] = track(lin / n, cfg.body_linear_velocity_sigma());
  terms[kBodyAngularVelocity] = track(ang / n, cfg.body_angular_velocity_sigma());

  double rate = 0, limit = 0;
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double d = in.action[j] - in.prev_action[j];
    rate += d * d;
    limit += std::max(0.0, in.soft_lower[j] - in.joint_pos[j]) + std::max(0.0, in.joint_pos[j] - in.soft_upper[j]);
  }
  terms[kActionRate] = rate;
  terms[kJointLimit] = limit;
  terms[kUndesiredContacts] = in.undesired_contacts;
  terms[kFeetSlip] = in.feet_slip;
}

double WeightedReward(const double* t, const config::RewardConfig& c, double step_dt_s) {
  const double sum = c.anchor_orientation_weight() * t[kAnchorOrientation] +
                     c.body_position_weight() * t[kBodyPosition] +
                     c.body_orientation_weight() * t[kBodyOrientation] +
                     c.body_linear_velocity_weight() * t[kBodyLinearVelocity] +
                     c.body_angular_velocity_weight() * t[kBodyAngularVelocity] +
                     c.action_rate_weight() * t[kActionRate] + c.joint_limit_weight() * t[kJointLimit] +
                     c.undesired_contacts_weight() * t[kUndesiredContacts] + c.feet_slip_weight() * t[kFeetSlip];
  return c.scale_by_step_dt() ? sum * step_dt_s : sum;
}

}  // namespace rgmt::env
