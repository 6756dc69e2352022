#include "common/env/env.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>

#include "tests/common/env/env_testing.h"

// Counts heap allocations so a test can prove Step() allocates nothing.
static std::atomic<long> g_allocations{0};
void* operator new(size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace rgmt::env {
namespace {

using testing::ClipOf;
using testing::DefaultOptions;
using testing::MakeEnv;

Eigen::MatrixXf RandomActions(int envs, std::mt19937_64& rng, float scale = 0.3f) {
  std::normal_distribution<float> n(0.f, scale);
  Eigen::MatrixXf a(kActionDim, envs);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = n(rng);
  return a;
}

TEST(PdGainsTest, BeyondMimicFormulas) {
  config::ControlConfig c;
  const PdGains g = PdGains::FromConfig(c);
  const double w = 2 * M_PI * 10;
  EXPECT_NEAR(g.kp[0], sim::kArmature[0] * w * w, 1e-9);
  EXPECT_NEAR(g.kd[0], 2 * 2 * sim::kArmature[0] * w, 1e-9);
  EXPECT_NEAR(g.action_scale[3], 0.25 * sim::kEffortLimit[3] / g.kp[3], 1e-12);
}

TEST(EnvOptionsTest, RefusesBadCounts) {
  EnvOptions o = DefaultOptions(4, false);
  o.num_consolidation = 5;
  EXPECT_EQ(o.Validate().message(), "num_consolidation (5) must be in [0, num_envs (4)]");
  o.num_envs = 0;
  EXPECT_EQ(o.Validate().message(), "num_envs (0) must be >= 1");
}

TEST(EnvConfigTest, BadEnvironmentValuesUseTheConfigErrorStyle) {
  StatusOr<config::RunConfig> c =
      config::ParseRunConfig("env {\n  control { decimation: 0 }\n}\n", "env.textproto");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().message(), "env.textproto:2: env.control.decimation (0) must be >= 1");
  c = config::ParseRunConfig("", "x", {"env.termination.root_height_threshold_m=-1"});
  EXPECT_NE(c.status().message().find("env.termination.root_height_threshold_m (-1) must be > 0"),
            std::string::npos);
}

TEST(BatchedEnvTest, ShapesRolesAndBuffers) {
  auto env = MakeEnv(DefaultOptions(5, true), /*num_consolidation=*/2);
  ASSERT_NE(env, nullptr);
  EXPECT_EQ(env->num_envs(), 5);
  EXPECT_EQ(env->actor_obs().rows(), 10 * 64 + 10 * 29 + 21 * 38);
  EXPECT_EQ(env->actor_obs().cols(), 5);
  EXPECT_EQ(env->critic_obs().rows(), env->layout().critic_dim());
  EXPECT_EQ(env->role(0), Role::kAcquisition);
  EXPECT_EQ(env->role(2), Role::kAcquisition);
  EXPECT_EQ(env->role(3), Role::kConsolidation);
  EXPECT_EQ(env->role(4), Role::kConsolidation);
  std::mt19937_64 rng(1);
  env->Step(RandomActions(5, rng));
  EXPECT_EQ(env->result().reward.size(), 5);
  EXPECT_EQ(env->result().terms.rows(), kNumRewardTerms);
  EXPECT_TRUE(env->actor_obs().allFinite());
  EXPECT_TRUE(env->critic_obs().allFinite());
}

TEST(BatchedEnvTest, PdTorqueFollowsTheFormula) {
  // One 20 ms substep per 50 Hz policy step, so ctrl is the torque computed from the reset
  // state: tau = Kp (q_ref + s a - q) - Kd qdot, clipped to the effort limit.
  EnvOptions o = DefaultOptions(1, false);
  o.env.mutable_control()->set_decimation(1);
  o.env.mutable_control()->set_physics_dt_s(0.02);
  auto env = MakeEnv(o);
  const auto lib = testing::ShippedLibrary();
  const auto clips = motion::AllClips(*lib);
  const int c = ClipOf("squat");
  env->ResetEnvTo(0, c, 10);
  const motion::MotionView view(lib->motions(clips[c].motion));
  const float* q_ref = view.joint_pos(clips[c].start_frame + 10);
  Eigen::MatrixXf a = Eigen::MatrixXf::Zero(kActionDim, 1);
  a(3, 0) = 0.5f;   // a moderate residual on the left knee
  a(0, 0) = 40.0f;  // a huge one on the left hip pitch: clipped to the effort limit
  const PdGains& g = env->gains();
  std::array<double, kActionDim> expected;
  for (int j = 0; j < kActionDim; ++j) {
    const double q_tar = q_ref[j] + g.action_scale[j] * a(j, 0);
    expected[j] = std::clamp(
        g.kp[j] * (q_tar - env->data(0)->qpos[7 + j]) - g.kd[j] * env->data(0)->qvel[6 + j],
        -g.effort[j], g.effort[j]);
  }
  env->Step(a);
  for (int j = 0; j < kActionDim; ++j) EXPECT_NEAR(env->data(0)->ctrl[j], expected[j], 1e-9) << j;
  EXPECT_DOUBLE_EQ(std::fabs(env->data(0)->ctrl[0]), g.effort[0]);
}

TEST(BatchedEnvTest, DefaultTimingIs2msPhysicsAnd50HzPolicy) {
  auto env = MakeEnv(DefaultOptions(1, false));
  EXPECT_NEAR(env->model(0)->opt.timestep, 0.002, 1e-15);
  env->ResetEnvTo(0, ClipOf("stand"), 0);
  const double t0 = env->data(0)->time;
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  EXPECT_NEAR(env->data(0)->time - t0, 0.02, 1e-12);
}

TEST(BatchedEnvTest, MotionsAtAnotherRateAreRefused) {
  EnvOptions o = DefaultOptions(1, false);
  o.env.mutable_control()->set_decimation(5);  // 100 Hz policy, 50 Hz motions
  auto lib = testing::ShippedLibrary();
  auto clips = motion::AllClips(*lib);
  StatusOr<std::unique_ptr<BatchedEnv>> env = BatchedEnv::Create(o, lib, clips, clips);
  ASSERT_FALSE(env.ok());
  EXPECT_NE(env.status().message().find("fps; the policy runs at 100"), std::string::npos)
      << env.status().message();
}

TEST(BatchedEnvTest, FixedSeedRolloutIsBitIdentical) {
  auto run = [](uint64_t seed) {
    auto env = MakeEnv(DefaultOptions(3, true, seed), 1);
    std::mt19937_64 rng(99);
    std::vector<float> trace;
    for (int t = 0; t < 60; ++t) {
      env->Step(RandomActions(3, rng));
      trace.insert(trace.end(), env->actor_obs().data(),
                   env->actor_obs().data() + env->actor_obs().size());
      trace.insert(trace.end(), env->result().reward.data(), env->result().reward.data() + 3);
    }
    return trace;
  };
  const std::vector<float> a = run(5), b = run(5), c = run(6);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
  EXPECT_NE(std::memcmp(a.data(), c.data(), a.size() * sizeof(float)), 0);
}

TEST(BatchedEnvTest, StepAllocatesNothing) {
  auto env = MakeEnv(DefaultOptions(4, true), 1);
  std::mt19937_64 rng(3);
  std::vector<Eigen::MatrixXf> actions;
  for (int t = 0; t < 80; ++t) actions.push_back(RandomActions(4, rng, 1.0f));
  for (int t = 0; t < 5; ++t) env->Step(actions[t]);
  int resets = 0;
  const long before = g_allocations.load();
  for (int t = 5; t < 80; ++t) {
    env->Step(actions[t]);
    resets += static_cast<int>(env->result().finished.size());
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(resets, 0);  // the path through episode resets was exercised too
}

// The parts of step_times() cover Step: each part that ran is counted, and their sum lies
// within the wall time of the steps (the pipeline benchmark's time split reads them).
TEST(BatchedEnvTest, StepTimesSplitTheStepsWallTime) {
  auto env = MakeEnv(DefaultOptions(4, true), 1);
  std::mt19937_64 rng(3);
  const StepTimes before = env->step_times();
  EXPECT_EQ(before.total(), 0);
  int resets = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int t = 0; t < 80; ++t) {
    env->Step(RandomActions(4, rng, 1.0f));
    resets += static_cast<int>(env->result().finished.size());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const StepTimes& times = env->step_times();
  ASSERT_GT(resets, 0);
  EXPECT_GT(times.physics_s, 0);
  EXPECT_GT(times.task_s, 0);
  EXPECT_GT(times.observation_s, 0);
  EXPECT_GT(times.reset_s, 0);
  EXPECT_LE(times.total(), wall);
  // Physics is the larger part of a step (4 substeps of mj_step against one observation).
  EXPECT_GT(times.physics_s, times.observation_s);
}

TEST(BatchedEnvTest, ReferenceEndIsATimeOutNotAFailure) {
  auto env = MakeEnv(DefaultOptions(1, false));
  const auto clips = motion::AllClips(*testing::ShippedLibrary());
  const int c = ClipOf("stand");
  env->ResetEnvTo(0, c, clips[c].num_frames - 2);
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  EXPECT_EQ(env->result().timeout[0], 1);
  EXPECT_EQ(env->result().failure[0], 0);
  ASSERT_EQ(env->result().finished.size(), 1u);
  EXPECT_TRUE(env->result().finished[0].timed_out);
  EXPECT_EQ(env->result().finished[0].length, 1);
}

TEST(BatchedEnvTest, RootHeightDeviationIsAFailure) {
  auto env = MakeEnv(DefaultOptions(1, false));
  const int c = ClipOf("stand");
  env->ResetEnvTo(0, c, 20);
  mjData* d = env->data(0);
  d->qpos[2] += 0.35;  // 35 cm above the reference: > 0.2 m after one step
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  EXPECT_EQ(env->result().failure[0], 1);
  EXPECT_EQ(env->result().timeout[0], 0);
  ASSERT_EQ(env->result().finished.size(), 1u);
  const EpisodeStats& e = env->result().finished[0];
  EXPECT_TRUE(e.failed);
  EXPECT_EQ(e.start_bin, env->layout_of(Role::kAcquisition).BinOf(c, 20));
  EXPECT_EQ(e.end_bin, e.start_bin);
}

TEST(BatchedEnvTest, ThresholdIsConfigurable) {
  EnvOptions o = DefaultOptions(1, false);
  o.env.mutable_termination()->set_root_height_threshold_m(0.5);
  auto env = MakeEnv(o);
  env->ResetEnvTo(0, ClipOf("stand"), 20);
  env->data(0)->qpos[2] += 0.35;
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  EXPECT_EQ(env->result().failure[0], 0);
}

TEST(BatchedEnvTest, DivergenceIsACountedTruncation) {
  auto env = MakeEnv(DefaultOptions(1, false));
  env->ResetEnvTo(0, ClipOf("stand"), 20);
  mjData* d = env->data(0);
  for (int k = 0; k < 35; ++k) d->qvel[k] = 1e12;  // MuJoCo resets this and warns
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  EXPECT_EQ(env->result().diverged[0], 1);
  EXPECT_EQ(env->result().failure[0], 0);
  EXPECT_EQ(env->result().timeout[0], 0);
  EXPECT_EQ(env->diverged_count(), 1);
  EXPECT_EQ(env->result().reward[0], 0.f);
  ASSERT_EQ(env->result().finished.size(), 1u);
  EXPECT_TRUE(env->result().finished[0].diverged);
}

TEST(BatchedEnvTest, ResetPutsTheRobotOnTheReference) {
  auto env = MakeEnv(DefaultOptions(1, false));
  const auto lib = testing::ShippedLibrary();
  const auto clips = motion::AllClips(*lib);
  const int c = ClipOf("walk_in_place");
  env->ResetEnvTo(0, c, 33);
  const motion::MotionView view(lib->motions(clips[c].motion));
  double qpos[sim::kNq], qvel[sim::kNv];
  view.Qpos(clips[c].start_frame + 33, qpos);
  view.Qvel(clips[c].start_frame + 33, qvel);
  for (int k = 0; k < sim::kNq; ++k) EXPECT_DOUBLE_EQ(env->data(0)->qpos[k], qpos[k]) << k;
  for (int k = 0; k < sim::kNv; ++k) EXPECT_DOUBLE_EQ(env->data(0)->qvel[k], qvel[k]) << k;
  EXPECT_EQ(env->frame(0), 33);
}

TEST(BatchedEnvTest, TransitionsCarryTheirBinAndEpisodesReachTheSampler) {
  auto env = MakeEnv(DefaultOptions(2, false));
  const int c = ClipOf("squat");
  env->ResetEnvTo(0, c, 60);
  env->ResetEnvTo(1, c, 0);
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 2));
  const sim::BinLayout& l = env->layout_of(Role::kAcquisition);
  EXPECT_EQ(env->result().bin[0], l.BinOf(c, 60));
  EXPECT_EQ(env->result().bin[1], l.BinOf(c, 0));
  EXPECT_EQ(env->result().clip[0], c);
  EXPECT_EQ(l.BinOf(c, 60), l.first_bin(c) + 1);
}

TEST(BatchedEnvTest, ZeroActionsRunEpisodesToTheirEnd) {
  // With the a = 0 residual, the robot follows the reference with PD only; episodes end by
  // failure or time-out and are reported with consistent lengths.
  auto env = MakeEnv(DefaultOptions(4, true));
  int finished = 0;
  for (int t = 0; t < 300; ++t) {
    env->Step(Eigen::MatrixXf::Zero(kActionDim, 4));
    for (const EpisodeStats& e : env->result().finished) {
      ++finished;
      EXPECT_GE(e.length, 1);
      EXPECT_TRUE(e.failed || e.timed_out || e.diverged);
      EXPECT_LE(e.start_bin, e.end_bin);
    }
  }
  EXPECT_GT(finished, 0);
}

TEST(BatchedEnvTest, RobotBodyVelocitiesAreThoseOfTheBodyOrigins) {
  // The reference's body velocities are finite differences of body origins (xpos), so the
  // robot's must be the velocity at xpos too, not at the body's centre of mass. With a fast
  // spin the two differ by omega x (xipos - xpos), tenths of a m/s.
  auto env = MakeEnv(DefaultOptions(1, false));
  env->ResetEnvTo(0, ClipOf("walk_in_place"), 20);
  const mjModel* m = env->model(0);
  mjData* d = env->data(0);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 3.0);
  for (int k = 0; k < m->nv; ++k) d->qvel[k] = n(rng);
  mj_forward(m, d);
  BodyState before, after;
  env->RobotBodies(0, &before);
  const double h = 1e-6;
  std::vector<double> qpos(d->qpos, d->qpos + m->nq);
  mj_integratePos(m, d->qpos, d->qvel, h);
  mj_kinematics(m, d);
  env->RobotBodies(0, &after);
  double max_err = 0;
  for (int b = 0; b < sim::kNumTracked; ++b) {
    for (int k = 0; k < 3; ++k) {
      max_err = std::max(
          max_err, std::fabs((after.pos[b][k] - before.pos[b][k]) / h - before.lin_vel[b][k]));
    }
  }
  EXPECT_LT(max_err, 1e-3);
  std::copy(qpos.begin(), qpos.end(), d->qpos);
}

TEST(BatchedEnvTest, RewardComparesTheNewStateWithTheReferenceOfItsOwnTime) {
  // The action at frame t targets q_ref(t) + s a and is held for one policy step; the state
  // it produces belongs to time t + 1 and is rewarded (and checked for failure) against
  // ref(t + 1), the frame the reference is at by then.
  auto env = MakeEnv(DefaultOptions(1, false));
  const int c = ClipOf("squat");
  env->ResetEnvTo(0, c, 40);
  env->Step(Eigen::MatrixXf::Zero(kActionDim, 1));
  ASSERT_EQ(env->frame(0), 41);
  BodyState robot, ref_next, ref_now;
  env->RobotBodies(0, &robot);
  env->ReferenceBodies(0, 41, &ref_next);
  env->ReferenceBodies(0, 40, &ref_now);
  auto terms_against = [&](const BodyState& ref) {
    RewardInputs in;
    const std::array<double, kActionDim> zero{};
    std::array<double, kActionDim> q, lo, hi;
    for (int j = 0; j < kActionDim; ++j) {
      q[j] = env->data(0)->qpos[7 + j];
      lo[j] = -1e9;
      hi[j] = 1e9;
    }
    in.robot = &robot;
    in.ref = &ref;
    in.action = zero.data();
    in.prev_action = zero.data();
    in.joint_pos = q.data();
    in.soft_lower = lo.data();
    in.soft_upper = hi.data();
    std::array<double, kNumRewardTerms> t{};
    ComputeRewardTerms(in, DefaultOptions(1, false).env.reward(), t.data());
    return t;
  };
  const auto next = terms_against(ref_next), now = terms_against(ref_now);
  bool differs = false;
  for (int k = 0; k < kNumRewardTerms; ++k) differs |= std::fabs(next[k] - now[k]) > 1e-9;
  ASSERT_TRUE(differs) << "the squat moves between frames 40 and 41";
  // The tracking terms (the first five) are those against ref(t + 1).
  for (int k = 0; k < 5; ++k)
    EXPECT_NEAR(env->result().terms(k, 0), next[k], 1e-9) << RewardTermName(k);
}

}  // namespace
}  // namespace rgmt::env
