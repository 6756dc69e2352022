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
  const double yaw =
      std::atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
  out[0] = std::cos(yaw / 2);
  out[1] = 0;
  out[2] = 0;
  out[3] = std::sin(yaw / 2);
}

}  // namespace

const std::array<RewardTermSpec, kNumRewardTerms>& RewardTerms() {
  using C = config::RewardConfig;
  static const std::array<RewardTermSpec, kNumRewardTerms> kTable = {{
      {kAnchorOrientation, "anchor_ori", &C::anchor_orientation_weight,
       &C::anchor_orientation_sigma},
      {kBodyPosition, "body_pos", &C::body_position_weight, &C::body_position_sigma},
      {kBodyOrientation, "body_ori", &C::body_orientation_weight, &C::body_orientation_sigma},
      {kBodyLinearVelocity, "body_lin_vel", &C::body_linear_velocity_weight,
       &C::body_linear_velocity_sigma},
      {kBodyAngularVelocity, "body_ang_vel", &C::body_angular_velocity_weight,
       &C::body_angular_velocity_sigma},
      {kActionRate, "action_rate", &C::action_rate_weight, nullptr},
      {kJointLimit, "joint_limit", &C::joint_limit_weight, nullptr},
      {kUndesiredContacts, "undesired_contacts", &C::undesired_contacts_weight, nullptr},
      {kFeetSlip, "feet_slip", &C::feet_slip_weight, nullptr},
  }};
  return kTable;
}

const char* RewardTermName(int term) {
  return term >= 0 && term < kNumRewardTerms ? RewardTerms()[static_cast<size_t>(term)].name : "?";
}

int RewardTermIndex(std::string_view name) {
  for (const RewardTermSpec& t : RewardTerms()) {
    if (name == t.name) return t.term;
  }
  return -1;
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
    double d[3] = {ref.pos[b][0] - ref.pos[a][0], ref.pos[b][1] - ref.pos[a][1],
                   ref.pos[b][2] - ref.pos[a][2]};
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

  // Mean squared errors of the tracking terms; each becomes exp(-err / sigma^2) below.
  const double anchor = QuatAngle(robot.quat[a].data(), ref.quat[a].data());
  double pos = 0, ori = 0, lin = 0, ang = 0;
  for (int b = 0; b < sim::kNumTracked; ++b) {
    pos += Sq3(robot.pos[b], rel.pos[b]);
    const double angle = QuatAngle(robot.quat[b].data(), rel.quat[b].data());
    ori += angle * angle;
    lin += Sq3(robot.lin_vel[b], ref.lin_vel[b]);
    ang += Sq3(robot.ang_vel[b], ref.ang_vel[b]);
  }
  terms[kAnchorOrientation] = anchor * anchor;
  terms[kBodyPosition] = pos / n;
  terms[kBodyOrientation] = ori / n;
  terms[kBodyLinearVelocity] = lin / n;
  terms[kBodyAngularVelocity] = ang / n;

  double rate = 0, limit = 0;
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double d = in.action[j] - in.prev_action[j];
    rate += d * d;
    limit += std::max(0.0, in.soft_lower[j] - in.joint_pos[j]) +
             std::max(0.0, in.joint_pos[j] - in.soft_upper[j]);
  }
  terms[kActionRate] = rate;
  terms[kJointLimit] = limit;
  terms[kUndesiredContacts] = in.undesired_contacts;
  terms[kFeetSlip] = in.feet_slip;
  for (const RewardTermSpec& t : RewardTerms()) {
    if (t.sigma == nullptr) continue;
    const double sigma = (cfg.*t.sigma)();
    terms[t.term] = std::exp(-terms[t.term] / (sigma * sigma));
  }
}

double WeightedReward(const double* t, const config::RewardConfig& c, double step_dt_s) {
  double sum = 0;
  for (const RewardTermSpec& term : RewardTerms()) sum += (c.*term.weight)() * t[term.term];
  return c.scale_by_step_dt() ? sum * step_dt_s : sum;
}

}  // namespace rgmt::env
