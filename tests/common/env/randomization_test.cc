#include "common/env/randomization.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/env/env.h"
#include "tests/common/env/env_testing.h"

namespace rgmt::env {
namespace {

// Resets env 0 many times and checks every randomized model quantity lies in its range and
// actually varies.
TEST(RandomizationTest, DynamicsRowsChangeTheModelWithinTheirRanges) {
  auto env = testing::MakeEnv(testing::DefaultOptions(1, true));
  const config::RandomizationConfig c = config::RandomizationConfig();
  sim::ModelPtr nominal = sim::LoadG1Model().value();
  const int pelvis = mj_name2id(nominal.get(), mjOBJ_BODY, "pelvis");
  double fmin = 1e9, fmax = -1e9, mmin = 1e9, mmax = -1e9;
  double cx = 0, cz = 0, smin = 1e9, smax = -1e9, kmin = 1e9, kmax = -1e9, zmin = 1e9, zmax = -1e9,
         amin = 1e9, amax = -1e9;
  for (int r = 0; r < 200; ++r) {
    env->ResetEnvTo(0, 0, 0);
    const mjModel* m = env->model(0);
    const EpisodeDynamics& e = env->dynamics(0);
    const double f = m->geom_friction[0];
    for (int g = 0; g < m->ngeom; ++g) ASSERT_EQ(m->geom_friction[3 * g], f);
    fmin = std::min(fmin, f);
    fmax = std::max(fmax, f);
    const double dm = m->body_mass[pelvis] - nominal->body_mass[pelvis];
    EXPECT_NEAR(dm, e.added_base_mass_kg, 1e-12);
    mmin = std::min(mmin, dm);
    mmax = std::max(mmax, dm);
    const double ox = m->body_ipos[3 * pelvis] - nominal->body_ipos[3 * pelvis];
    const double oz = m->body_ipos[3 * pelvis + 2] - nominal->body_ipos[3 * pelvis + 2];
    EXPECT_LE(std::fabs(ox), c.base_com_offset_x_m());
    EXPECT_LE(std::fabs(oz), c.base_com_offset_yz_m());
    cx = std::max(cx, std::fabs(ox));
    cz = std::max(cz, std::fabs(oz));
    for (int j = 0; j < sim::kNumJoints; ++j) {
      smin = std::min(smin, e.motor_strength[j]);
      smax = std::max(smax, e.motor_strength[j]);
      kmin = std::min({kmin, e.kp_scale[j], e.kd_scale[j]});
      kmax = std::max({kmax, e.kp_scale[j], e.kd_scale[j]});
      zmin = std::min(zmin, e.zero_offset[j]);
      zmax = std::max(zmax, e.zero_offset[j]);
      const double as = m->dof_armature[6 + j] / nominal->dof_armature[6 + j];
      EXPECT_NEAR(as, e.armature_scale[j], 1e-12);
      amin = std::min(amin, as);
      amax = std::max(amax, as);
    }
  }
  EXPECT_GE(fmin, 0.10);
  EXPECT_LE(fmax, 1.75);
  EXPECT_GT(fmax - fmin, 1.0);
  EXPECT_GE(mmin, -3.0);
  EXPECT_LE(mmax, 6.0);
  EXPECT_GT(mmax - mmin, 5.0);
  EXPECT_GT(cx, 0.01);
  EXPECT_GT(cz, 0.02);
  EXPECT_GE(smin, 0.8);
  EXPECT_LE(smax, 1.2);
  EXPECT_GT(smax - smin, 0.3);
  EXPECT_GE(kmin, 0.8);
  EXPECT_LE(kmax, 1.2);
  EXPECT_GT(kmax - kmin, 0.3);
  EXPECT_GE(zmin, -0.01);
  EXPECT_LE(zmax, 0.01);
  EXPECT_GT(zmax - zmin, 0.015);
  EXPECT_GE(amin, 1.0);
  EXPECT_LE(amax, 1.05);
  EXPECT_GT(amax - amin, 0.04);
}

TEST(RandomizationTest, OffRowsKeepTheNominalModel) {
  auto opts = testing::DefaultOptions(1, true);
  opts.env.mutable_randomization()->set_friction(false);
  opts.env.mutable_randomization()->set_added_base_mass(false);
  auto env = testing::MakeEnv(opts);
  sim::ModelPtr nominal = sim::LoadG1Model().value();
  for (int r = 0; r < 5; ++r) {
    env->ResetEnvTo(0, 0, 0);
    for (int g = 0; g < nominal->ngeom; ++g)
      EXPECT_EQ(env->model(0)->geom_friction[3 * g], nominal->geom_friction[3 * g]);
    for (int b = 0; b < nominal->nbody; ++b)
      EXPECT_EQ(env->model(0)->body_mass[b], nominal->body_mass[b]);
  }
}

TEST(RandomizationTest, TheRampScalesEveryRangeAboutItsNominalValue) {
  config::RandomizationConfig c;
  c.set_ramp_updates(200);
  EXPECT_DOUBLE_EQ(RampStrength(c, 0), 0.0);
  EXPECT_DOUBLE_EQ(RampStrength(c, 50), 0.25);
  EXPECT_DOUBLE_EQ(RampStrength(c, 400), 1.0);
  EXPECT_DOUBLE_EQ(RampStrength(config::RandomizationConfig(), 0), 1.0);  // no ramp: full
  const config::RandomizationConfig h = ScaledRandomization(c, 0.5);
  EXPECT_DOUBLE_EQ(h.friction_min(), 1.0 + 0.5 * (0.10 - 1.0));
  EXPECT_DOUBLE_EQ(h.friction_max(), 1.0 + 0.5 * (1.75 - 1.0));
  EXPECT_DOUBLE_EQ(h.motor_strength_min(), 0.9);
  EXPECT_DOUBLE_EQ(h.added_base_mass_max_kg(), 3.0);
  EXPECT_DOUBLE_EQ(h.push_linear_xy_mps(), 0.25);
  EXPECT_DOUBLE_EQ(h.noise_joint_velocity_radps(), 0.25);
  EXPECT_DOUBLE_EQ(h.command_joint_pose_rad(), 0.05);
  EXPECT_DOUBLE_EQ(h.push_interval_min_s(), c.push_interval_min_s());  // intervals stay
  EXPECT_EQ(ScaledRandomization(c, 1.0).SerializeAsString(), c.SerializeAsString());
}

TEST(RandomizationTest, AnEnvAtStrengthZeroRunsTheNominalDynamics) {
  auto opts = testing::DefaultOptions(1, true);
  opts.randomization_strength = 0.0;  // from its first episode on (an actor at update 0)
  auto env = testing::MakeEnv(opts);
  sim::ModelPtr nominal = sim::LoadG1Model().value();
  EXPECT_DOUBLE_EQ(env->model(0)->geom_friction[0], 1.0);
  EXPECT_EQ(env->dynamics(0).added_base_mass_kg, 0.0);
  for (int r = 0; r < 5; ++r) {
    env->ResetEnvTo(0, 0, 0);
    for (int g = 0; g < nominal->ngeom; ++g)
      EXPECT_DOUBLE_EQ(env->model(0)->geom_friction[3 * g], 1.0);
    for (int b = 0; b < nominal->nbody; ++b)
      EXPECT_EQ(env->model(0)->body_mass[b], nominal->body_mass[b]);
    EXPECT_EQ(env->dynamics(0).motor_strength[3], 1.0);
  }
  // Back at full strength the episodes are randomized again.
  env->SetRandomizationStrength(1.0);
  bool varied = false;
  for (int r = 0; r < 5; ++r) {
    env->ResetEnvTo(0, 0, 0);
    varied |= env->model(0)->geom_friction[0] != 1.0;
  }
  EXPECT_TRUE(varied);
}

TEST(RandomizationTest, ZeroOffsetShiftsTheJointReading) {
  auto env = testing::MakeEnv(testing::DefaultOptions(1, true));
  env->ResetEnvTo(0, testing::ClipOf("stand"), 0);
  // Critic o_t is noise- and offset-free; the actor's reading adds offset and noise, so the
  // difference is within offset + noise bounds.
  const ObsLayout& l = env->layout();
  const float* actor_now = env->actor_obs().col(0).data() + (l.history - 1) * kPropDim;
  const float* critic_now = env->critic_obs().col(0).data();
  const config::RandomizationConfig c;
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double diff = actor_now[kPropJointPos + j] - critic_now[kPropJointPos + j];
    EXPECT_LE(std::fabs(diff - env->dynamics(0).zero_offset[j]),
              c.noise_joint_position_rad() + 1e-5);
  }
}

TEST(RandomizationTest, ObservationNoiseAndPerStepTokenPerturbationStayInRange) {
  EnvOptions o = testing::DefaultOptions(2, true);
  o.env.mutable_randomization()->set_command_perturbation_mode(config::PER_STEP_TOKENS);
  auto env = testing::MakeEnv(o);
  const ObsLayout& l = env->layout();
  const config::RandomizationConfig c;
  double max_g = 0, max_w = 0, max_qd = 0, max_tv = 0, max_tw = 0, max_tg = 0, max_tq = 0;
  for (int r = 0; r < 50; ++r) {
    env->Step(Eigen::MatrixXf::Zero(kActionDim, 2));
    for (int i = 0; i < 2; ++i) {
      const float* a = env->actor_obs().col(i).data();
      const float* cr = env->critic_obs().col(i).data();
      const float* now = a + (l.history - 1) * kPropDim;
      for (int k = 0; k < 3; ++k) {
        max_g = std::max<double>(max_g, std::fabs(now[kPropGravity + k] - cr[kPropGravity + k]));
        max_w = std::max<double>(max_w, std::fabs(now[kPropAngVel + k] - cr[kPropAngVel + k]));
      }
      for (int j = 0; j < sim::kNumJoints; ++j) {
        max_qd =
            std::max<double>(max_qd, std::fabs(now[kPropJointVel + j] - cr[kPropJointVel + j]));
      }
      for (int t = 0; t < l.tokens(); ++t) {
        const float* ta = a + l.ref_offset() + t * kTokenDim;
        const float* tc = cr + l.critic_ref() + t * kTokenDim;
        for (int k = 0; k < 3; ++k) {
          max_tv = std::max<double>(max_tv, std::fabs(ta[kTokenLinVel + k] - tc[kTokenLinVel + k]));
          max_tw = std::max<double>(max_tw, std::fabs(ta[kTokenAngVel + k] - tc[kTokenAngVel + k]));
          max_tg =
              std::max<double>(max_tg, std::fabs(ta[kTokenGravity + k] - tc[kTokenGravity + k]));
        }
        for (int j = 0; j < sim::kNumJoints; ++j) {
          max_tq =
              std::max<double>(max_tq, std::fabs(ta[kTokenJointPos + j] - tc[kTokenJointPos + j]));
        }
      }
    }
  }
  const double eps = 1e-5;
  EXPECT_LE(max_g, c.noise_gravity() + eps);
  EXPECT_GT(max_g, 0.5 * c.noise_gravity());
  EXPECT_LE(max_w, c.noise_angular_velocity_radps() + eps);
  EXPECT_GT(max_w, 0.5 * c.noise_angular_velocity_radps());
  EXPECT_LE(max_qd, c.noise_joint_velocity_radps() + eps);
  EXPECT_GT(max_qd, 0.5 * c.noise_joint_velocity_radps());
  EXPECT_LE(max_tv, c.command_linear_velocity_mps() + eps);
  EXPECT_GT(max_tv, 0.5 * c.command_linear_velocity_mps());
  EXPECT_LE(max_tw, c.command_angular_velocity_radps() + eps);
  EXPECT_GT(max_tw, 0.5 * c.command_angular_velocity_radps());
  EXPECT_LE(max_tg, c.command_gravity() + eps);
  EXPECT_GT(max_tg, 0.5 * c.command_gravity());
  EXPECT_LE(max_tq, c.command_joint_pose_rad() + eps);
  EXPECT_GT(max_tq, 0.5 * c.command_joint_pose_rad());
}

TEST(RandomizationTest, ResetStatePerturbationStartsOffTheReferenceAndKeepsTokensClean) {
  // The default reading of the paper's command-perturbation rows: the episode starts off the
  // reference (BeyondMimic's reset perturbation) and the actor sees the true command.
  EnvOptions o = testing::DefaultOptions(1, true);
  config::RandomizationConfig& r = *o.env.mutable_randomization();
  EXPECT_EQ(r.command_perturbation_mode(), config::RESET_STATE);
  r.set_observation_noise(false);
  r.set_push(false);
  auto env = testing::MakeEnv(o);
  const auto lib = testing::ShippedLibrary();
  const auto clips = motion::AllClips(*lib);
  const int c = testing::ClipOf("squat");
  const motion::MotionView view(lib->motions(clips[c].motion));
  double qpos[sim::kNq], qvel[sim::kNv];
  view.Qpos(clips[c].start_frame + 20, qpos);
  view.Qvel(clips[c].start_frame + 20, qvel);
  double max_v = 0, max_w = 0, max_q = 0, max_tilt = 0;
  for (int k = 0; k < 200; ++k) {
    env->ResetEnvTo(0, c, 20);
    const mjData* d = env->data(0);
    EXPECT_LE(std::fabs(d->qvel[2] - qvel[2]), r.command_linear_velocity_z_mps() + 1e-9);
    for (int i = 0; i < 3; ++i) {
      if (i < 2) max_v = std::max(max_v, std::fabs(d->qvel[i] - qvel[i]));
      max_w = std::max(max_w, std::fabs(d->qvel[3 + i] - qvel[3 + i]));
      EXPECT_DOUBLE_EQ(d->qpos[i], qpos[i]);  // the root position stays on the reference
    }
    for (int j = 0; j < sim::kNumJoints; ++j)
      max_q = std::max(max_q, std::fabs(d->qpos[7 + j] - qpos[7 + j]));
    // Tilt: the angle between the robot's and the reference's up axes.
    double up_robot[3], up_ref[3];
    const double z[3] = {0, 0, 1};
    mju_rotVecQuat(up_robot, z, d->qpos + 3);
    mju_rotVecQuat(up_ref, z, qpos + 3);
    max_tilt = std::max(max_tilt, std::acos(std::clamp(mju_dot3(up_robot, up_ref), -1.0, 1.0)));
    // Actor tokens equal the critic's clean ones.
    const ObsLayout& l = env->layout();
    const Eigen::VectorXf actor_ref =
        env->actor_obs().col(0).segment(l.ref_offset(), l.tokens() * kTokenDim);
    const Eigen::VectorXf critic_ref =
        env->critic_obs().col(0).segment(l.critic_ref(), l.tokens() * kTokenDim);
    ASSERT_EQ(actor_ref, critic_ref);
  }
  const double eps = 1e-9;
  EXPECT_LE(max_v, r.command_linear_velocity_mps() + eps);
  EXPECT_GT(max_v, 0.8 * r.command_linear_velocity_mps());
  EXPECT_LE(max_w, r.command_angular_velocity_radps() + eps);
  EXPECT_GT(max_w, 0.8 * r.command_angular_velocity_radps());
  EXPECT_LE(max_q, r.command_joint_pose_rad() + eps);
  EXPECT_GT(max_q, 0.8 * r.command_joint_pose_rad());
  EXPECT_LE(max_tilt, r.command_gravity() + 1e-6);
  EXPECT_GT(max_tilt, 0.5 * r.command_gravity());
  // A step later the tokens are still clean.
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  const ObsLayout& l = env->layout();
  EXPECT_EQ(
      Eigen::VectorXf(env->actor_obs().col(0).segment(l.ref_offset(), l.tokens() * kTokenDim)),
      Eigen::VectorXf(env->critic_obs().col(0).segment(l.critic_ref(), l.tokens() * kTokenDim)));
}

TEST(RandomizationTest, ResetStatePerturbationKeepsJointsInsideTheSoftLimits) {
  config::RandomizationConfig c;
  c.set_command_joint_pose_rad(0.5);
  sim::ModelPtr m = sim::LoadG1Model().value();
  Randomizer r(c, m.get());
  std::array<double, sim::kNumJoints> lo, hi;
  lo.fill(-0.2);
  hi.fill(0.2);
  std::mt19937_64 rng(3);
  for (int k = 0; k < 100; ++k) {
    double qpos[sim::kNq] = {0, 0, 0.8, 1, 0, 0, 0};
    double qvel[sim::kNv] = {};
    for (int j = 0; j < sim::kNumJoints; ++j)
      qpos[7 + j] = j == 0 ? 0.3 : 0.1;  // joint 0 already outside
    r.PerturbStartState(rng, lo.data(), hi.data(), qpos, qvel);
    EXPECT_NEAR(mju_norm(qpos + 3, 4), 1.0, 1e-12);
    EXPECT_LE(qpos[7], 0.3);  // never pushed further out
    EXPECT_GE(qpos[7], -0.2);
    for (int j = 1; j < sim::kNumJoints; ++j) {
      EXPECT_GE(qpos[7 + j], -0.2);
      EXPECT_LE(qpos[7 + j], 0.2);
    }
  }
}

TEST(RandomizationTest, MotorStrengthAboveOneRaisesTheTorqueLimit) {
  // A saturating residual gets strength x effort: the model copy's ctrlrange follows the
  // strength (MuJoCo clamped it at the nominal effort before).
  EnvOptions o = testing::DefaultOptions(1, true);
  config::RandomizationConfig& r = *o.env.mutable_randomization();
  for (auto set :
       {&config::RandomizationConfig::set_friction,
        &config::RandomizationConfig::set_added_base_mass,
        &config::RandomizationConfig::set_base_com_offset,
        &config::RandomizationConfig::set_pd_gain_scale,
        &config::RandomizationConfig::set_motor_zero_offset,
        &config::RandomizationConfig::set_armature_scale, &config::RandomizationConfig::set_push,
        &config::RandomizationConfig::set_observation_noise,
        &config::RandomizationConfig::set_command_perturbation}) {
    (r.*set)(false);
  }
  r.set_motor_strength_min(1.2);
  r.set_motor_strength_max(1.2);
  o.env.mutable_control()->set_decimation(1);  // one 20 ms substep: the torque of the reset state
  o.env.mutable_control()->set_physics_dt_s(0.02);
  auto env = testing::MakeEnv(o);
  ASSERT_NE(env, nullptr);
  env->ResetEnvTo(0, testing::ClipOf("stand"), 10);
  Eigen::MatrixXf a = Eigen::MatrixXf::Zero(kActionDim, 1);
  a(3, 0) = 100.f;  // left knee, far past saturation
  env->Step(a);
  EXPECT_NEAR(env->data(0)->actuator_force[3], 1.2 * sim::kEffortLimit[3], 1e-6);
}

TEST(RandomizationTest, PushesChangeTheBaseVelocityInRange) {
  config::RandomizationConfig c;
  sim::ModelPtr m = sim::LoadG1Model().value();
  Randomizer r(c, m.get());
  sim::DataPtr d = sim::MakeData(m.get());
  std::mt19937_64 rng(4);
  double max_xy = 0, max_yaw = 0;
  for (int k = 0; k < 500; ++k) {
    mj_resetData(m.get(), d.get());
    r.ApplyPush(rng, d.get());
    max_xy = std::max({max_xy, std::fabs(d->qvel[0]), std::fabs(d->qvel[1])});
    max_yaw = std::max(max_yaw, std::fabs(d->qvel[5]));
    EXPECT_LE(std::fabs(d->qvel[2]), c.push_linear_z_mps());
    EXPECT_EQ(d->qvel[6], 0.0);
  }
  EXPECT_LE(max_xy, c.push_linear_xy_mps());
  EXPECT_GT(max_xy, 0.4);
  EXPECT_LE(max_yaw, c.push_angular_yaw_radps());
  for (int k = 0; k < 100; ++k) {
    const double t = r.NextPushInterval(rng, true);
    EXPECT_GE(t, 1.0);
    EXPECT_LE(t, 3.0);
  }
  EXPECT_TRUE(std::isinf(r.NextPushInterval(rng, false)));
}

TEST(RandomizationTest, ConsolidationEnvsAreNotRandomizedByDefault) {
  auto env = testing::MakeEnv(testing::DefaultOptions(2, true), /*num_consolidation=*/1);
  sim::ModelPtr nominal = sim::LoadG1Model().value();
  for (int r = 0; r < 5; ++r) {
    env->ResetEnvTo(1, 0, 0);
    EXPECT_EQ(env->model(1)->geom_friction[0], nominal->geom_friction[0]);
    EXPECT_EQ(env->dynamics(1).motor_strength[0], 1.0);
  }
}

}  // namespace
}  // namespace rgmt::env
