#include "common/env/observation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/env/env.h"
#include "tests/common/env/env_testing.h"

namespace rgmt::env {
namespace {

// R(q)^T v written out from the rotation-matrix formula, independent of MuJoCo.
void InverseRotate(const double q[4], const double v[3], double out[3]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double R[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  for (int i = 0; i < 3; ++i) out[i] = R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2];
}

TEST(ObservationTest, LayoutSizes) {
  ObsLayout l;
  EXPECT_EQ(l.tokens(), 21);
  EXPECT_EQ(l.actor_dim(), 640 + 290 + 798);
  EXPECT_EQ(l.ref_offset(), 930);
  EXPECT_EQ(l.critic_dim(), 64 + 29 + 798 + 1 + 3 + 6 + 42 + 84 + 3);
}

TEST(ObservationTest, PropFromAHandBuiltState) {
  // Pelvis rolled by 0.3 rad, spinning, joints away from the default pose.
  mjData d{};
  double qpos[sim::kNq] = {}, qvel[sim::kNv] = {};
  d.qpos = qpos;
  d.qvel = qvel;
  const double th = 0.3;
  qpos[3] = std::cos(th / 2);
  qpos[4] = std::sin(th / 2);
  qvel[3] = 0.1;
  qvel[4] = -0.2;
  qvel[5] = 0.3;
  for (int j = 0; j < sim::kNumJoints; ++j) {
    qpos[7 + j] = sim::kDefaultPose[j] + 0.01 * j;
    qvel[6 + j] = -0.5 + 0.02 * j;
  }
  double offset[sim::kNumJoints];
  for (int j = 0; j < sim::kNumJoints; ++j) offset[j] = j == 5 ? 0.007 : 0.0;
  float prop[kPropDim];
  ComputeProp(&d, offset, prop);
  // Gravity in a frame rolled by th about x: (0, -sin th, -cos th).
  EXPECT_NEAR(prop[kPropGravity + 0], 0, 1e-6);
  EXPECT_NEAR(prop[kPropGravity + 1], -std::sin(th), 1e-6);
  EXPECT_NEAR(prop[kPropGravity + 2], -std::cos(th), 1e-6);
  EXPECT_FLOAT_EQ(prop[kPropAngVel + 2], 0.3f);
  EXPECT_NEAR(prop[kPropJointPos + 4], 0.04, 1e-6);
  EXPECT_NEAR(prop[kPropJointPos + 5], 0.05 + 0.007, 1e-6);
  EXPECT_NEAR(prop[kPropJointVel + 28], -0.5 + 0.56, 1e-6);
}

TEST(ObservationTest, TokenIsInTheReferenceRootFrame) {
  const double yaw = 1.1;
  const double q[4] = {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
  const double v[3] = {1.0, 0.0, 0.2}, w[3] = {0, 0, 2.0};
  double joints[sim::kNumJoints];
  for (int j = 0; j < sim::kNumJoints; ++j) joints[j] = 0.1 * j;
  float token[kTokenDim];
  ComputeRefToken(q, v, w, joints, token);
  EXPECT_NEAR(token[kTokenLinVel + 0], std::cos(yaw), 1e-6);
  EXPECT_NEAR(token[kTokenLinVel + 1], -std::sin(yaw), 1e-6);
  EXPECT_NEAR(token[kTokenLinVel + 2], 0.2, 1e-6);
  EXPECT_NEAR(token[kTokenAngVel + 2], 2.0, 1e-6);
  EXPECT_NEAR(token[kTokenGravity + 2], -1.0, 1e-6);
  EXPECT_NEAR(token[kTokenJointPos + 7], 0.7, 1e-6);
}

TEST(ObservationTest, HistoryShiftsOldestFirst) {
  ObservationHistory h(3);
  float p[kPropDim], a[kActionDim], out[3 * (kPropDim + kActionDim)];
  std::fill(p, p + kPropDim, 1.f);
  h.Reset(p);
  for (int k = 2; k <= 3; ++k) {
    std::fill(p, p + kPropDim, float(k));
    std::fill(a, a + kActionDim, float(10 * k));
    h.Push(p, a);
  }
  h.Write(out);
  EXPECT_EQ(out[0], 1.f);
  EXPECT_EQ(out[kPropDim], 2.f);
  EXPECT_EQ(out[2 * kPropDim], 3.f);
  EXPECT_EQ(out[3 * kPropDim], 0.f);  // action slot of the reset frame
  EXPECT_EQ(out[3 * kPropDim + kActionDim], 20.f);
  EXPECT_EQ(out[3 * kPropDim + 2 * kActionDim], 30.f);
  EXPECT_EQ(h.current_prop()[0], 3.f);
  EXPECT_EQ(h.last_action()[0], 30.f);
}

TEST(ObservationTest, EnvSlotsMatchTheReferenceState) {
  // DR off: after a reset onto frame f the robot is on the reference, so every slot can be
  // computed independently from the motion library.
  auto env = testing::MakeEnv(testing::DefaultOptions(1, false));
  const auto lib = testing::ShippedLibrary();
  const auto clips = motion::AllClips(*lib);
  const int c = testing::ClipOf("walk_in_place");
  const int f = 5;  // near the start: the window clamps frames before 0
  env->ResetEnvTo(0, c, f);
  const motion::MotionView view(lib->motions(clips[c].motion));
  const ObsLayout& l = env->layout();
  const float* obs = env->actor_obs().col(0).data();
  const float* critic = env->critic_obs().col(0).data();
  const int mf = clips[c].start_frame + f;
  double quat[4], qvel[sim::kNv];
  for (int k = 0; k < 4; ++k) quat[k] = view.root_quat(mf)[k];
  view.Qvel(mf, qvel);
  const double down[3] = {0, 0, -1};
  double g[3];
  InverseRotate(quat, down, g);
  // Current o_prop = last history frame; every history frame equals it after a reset.
  for (int h = 0; h < l.history; ++h) {
    const float* prop = obs + h * kPropDim;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(prop[kPropGravity + k], g[k], 1e-5);
      EXPECT_NEAR(prop[kPropAngVel + k], qvel[3 + k], 1e-5);
    }
    for (int j = 0; j < sim::kNumJoints; ++j) {
      EXPECT_NEAR(prop[kPropJointPos + j], view.joint_pos(mf)[j] - sim::kDefaultPose[j], 1e-5);
      EXPECT_NEAR(prop[kPropJointVel + j], view.joint_vel(mf)[j], 1e-5);
    }
  }
  for (int k = 0; k < l.history * kActionDim; ++k)
    EXPECT_EQ(obs[l.action_history_offset() + k], 0.f);
  // Reference tokens for frames f-10 .. f+10, clamped at the clip start.
  for (int k = -l.half_window; k <= l.half_window; ++k) {
    const int tf = clips[c].start_frame + std::clamp(f + k, 0, clips[c].num_frames - 1);
    const float* token = obs + l.ref_offset() + (k + l.half_window) * kTokenDim;
    double q[4], v[3], w[3], vv[3], ww[3], gg[3];
    for (int i = 0; i < 4; ++i) q[i] = view.root_quat(tf)[i];
    for (int i = 0; i < 3; ++i) {
      v[i] = view.root_lin_vel(tf)[i];
      w[i] = view.root_ang_vel(tf)[i];
    }
    InverseRotate(q, v, vv);
    InverseRotate(q, w, ww);
    InverseRotate(q, down, gg);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(token[kTokenLinVel + i], vv[i], 1e-5);
      EXPECT_NEAR(token[kTokenAngVel + i], ww[i], 1e-5);
      EXPECT_NEAR(token[kTokenGravity + i], gg[i], 1e-5);
    }
    for (int j = 0; j < sim::kNumJoints; ++j)
      EXPECT_NEAR(token[kTokenJointPos + j], view.joint_pos(tf)[j], 1e-6);
    // The critic's window is the same without perturbation.
    for (int i = 0; i < kTokenDim; ++i) {
      EXPECT_EQ(token[i], critic[l.critic_ref() + (k + l.half_window) * kTokenDim + i]);
    }
  }
  // Critic privileged slots.
  EXPECT_NEAR(critic[l.critic_ref_height()], view.root_pos(mf)[2], 1e-6);
  const int a = AnchorIndex();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(critic[l.critic_ref_anchor_pos() + i], 0, 1e-4);
  const float identity6[6] = {1, 0, 0, 0, 1, 0};
  for (int i = 0; i < 6; ++i)
    EXPECT_NEAR(critic[l.critic_ref_anchor_ori() + i], identity6[i], 1e-4);
  double qa[4];
  for (int i = 0; i < 4; ++i) qa[i] = view.body_quat(mf, a)[i];
  for (int b = 0; b < sim::kNumTracked; ++b) {
    double d[3], r[3];
    for (int i = 0; i < 3; ++i) d[i] = view.body_pos(mf, b)[i] - view.body_pos(mf, a)[i];
    InverseRotate(qa, d, r);
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(critic[l.critic_body_pos() + 3 * b + i], r[i], 1e-4) << b;
  }
  double v_base[3];
  InverseRotate(quat, qvel, v_base);  // qvel[0:3] is the world linear velocity
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(critic[l.critic_base_lin_vel() + i], v_base[i], 1e-5);
}

}  // namespace
}  // namespace rgmt::env
