#include "learner/rollout_storage.h"

#include <gtest/gtest.h>

#include <vector>

namespace rgmt::learner {
namespace {

constexpr int kEnvs = 3;
constexpr int kSteps = 4;
constexpr int kObs = 5;
constexpr int kCritic = 6;
constexpr int kAct = 2;

// One step's worth of per-env inputs whose every value encodes (step, env, feature).
struct StepData {
  explicit StepData(int step) {
    auto fill = [step](Eigen::MatrixXf& m, float base) {
      for (int e = 0; e < m.cols(); ++e) {
        for (int f = 0; f < m.rows(); ++f) m(f, e) = base + 100.0f * step + 10.0f * e + f;
      }
    };
    obs.resize(kObs, kEnvs);
    critic.resize(kCritic, kEnvs);
    act.resize(kAct, kEnvs);
    mean.resize(kAct, kEnvs);
    std_dev.resize(kAct, kEnvs);
    heads.resize(3, kEnvs);  // rows: log_prob, value, reward (as a network would emit)
    fill(obs, 0);
    fill(critic, 1000);
    fill(act, 2000);
    fill(mean, 3000);
    fill(std_dev, 4000);
    fill(heads, 5000);
    for (int e = 0; e < kEnvs; ++e) {
      failure.push_back(step == 1 && e == 0);
      timeout.push_back(step == 2 && e == 1);
      diverged.push_back(step == 3 && e == 2);
      role.push_back(static_cast<uint8_t>(e == 2 ? Role::kConsolidation : Role::kAcquisition));
      clip.push_back(7 + e);
      bin.push_back(10 * step + e);
      version.push_back(42);
    }
  }
  StepBatch Batch() const {
    return StepBatch{.actor_obs = obs,
                     .critic_obs = critic,
                     .actions = act,
                     .action_mean = mean,
                     .action_std = std_dev,
                     .log_prob = heads.row(0),
                     .value = heads.row(1),
                     .reward = heads.row(2),
                     .failure = failure,
                     .timeout = timeout,
                     .diverged = diverged,
                     .role = role,
                     .clip = clip,
                     .bin = bin,
                     .policy_version = version};
  }
  Eigen::MatrixXf obs, critic, act, mean, std_dev, heads;
  std::vector<uint8_t> failure, timeout, diverged, role;
  std::vector<int32_t> clip, bin;
  std::vector<int64_t> version;
};

TEST(RolloutStorageTest, TimeMajorLayout) {
  RolloutStorage s(kEnvs, kSteps, kObs, kCritic, kAct);
  EXPECT_EQ(s.size(), 12);
  EXPECT_FALSE(s.complete());
  for (int t = kSteps - 1; t >= 0; --t) s.Add(t, StepData(t).Batch());
  EXPECT_FALSE(s.complete());
  const Eigen::VectorXf last = Eigen::VectorXf::Constant(kEnvs, 9.0f);
  s.SetLastValues(last);
  EXPECT_TRUE(s.complete());
  for (int t = 0; t < kSteps; ++t) {
    for (int e = 0; e < kEnvs; ++e) {
      const int i = s.Index(t, e);
      EXPECT_EQ(i, t * kEnvs + e);
      EXPECT_EQ(s.StepOf(i), t);
      EXPECT_EQ(s.EnvOf(i), e);
      const float base = 100.0f * t + 10.0f * e;
      EXPECT_FLOAT_EQ(s.actor_obs()(4, i), base + 4);
      EXPECT_FLOAT_EQ(s.critic_obs()(5, i), 1000 + base + 5);
      EXPECT_FLOAT_EQ(s.actions()(1, i), 2000 + base + 1);
      EXPECT_FLOAT_EQ(s.action_mean()(0, i), 3000 + base);
      EXPECT_FLOAT_EQ(s.action_std()(1, i), 4000 + base + 1);
      EXPECT_FLOAT_EQ(s.log_prob()[i], 5000 + base);
      EXPECT_FLOAT_EQ(s.values()[i], 5000 + base + 1);
      EXPECT_FLOAT_EQ(s.rewards()[i], 5000 + base + 2);
      EXPECT_EQ(s.failure()[i], t == 1 && e == 0);
      EXPECT_EQ(s.timeout()[i], t == 2 && e == 1);
      EXPECT_EQ(s.diverged()[i], t == 3 && e == 2);
      EXPECT_EQ(s.clips()[i], 7 + e);
      EXPECT_EQ(s.bins()[i], 10 * t + e);
      EXPECT_EQ(s.policy_versions()[i], 42);
    }
  }
  EXPECT_FLOAT_EQ(s.last_values()[2], 9.0f);
  EXPECT_EQ(s.RoleIndices(Role::kConsolidation), (std::vector<int32_t>{2, 5, 8, 11}));
  EXPECT_EQ(s.RoleIndices(Role::kAcquisition).size(), 8u);
  s.Clear();
  EXPECT_FALSE(s.complete());
  EXPECT_FLOAT_EQ(s.actor_obs()(4, 0), 4.0f);  // memory kept
}

TEST(RolloutStorageTest, OutputBuffersAreWritable) {
  RolloutStorage s(kEnvs, kSteps, kObs, kCritic, kAct);
  ASSERT_EQ(s.advantages().size(), 12u);
  s.advantages()[3] = 1.5f;
  s.returns()[4] = 2.5f;
  s.normalized_advantages()[5] = 3.5f;
  const RolloutStorage& c = s;
  EXPECT_FLOAT_EQ(c.advantages()[3], 1.5f);
  EXPECT_FLOAT_EQ(c.returns()[4], 2.5f);
  EXPECT_FLOAT_EQ(c.normalized_advantages()[5], 3.5f);
}

TEST(RolloutStorageTest, ShapeErrorsAbortNamingTheField) {
  RolloutStorage s(kEnvs, kSteps, kObs, kCritic, kAct);
  StepData d(0);
  const Eigen::MatrixXf wrong = Eigen::MatrixXf::Zero(kObs + 1, kEnvs);
  StepBatch b = d.Batch();
  StepBatch bad_obs{.actor_obs = wrong,
                    .critic_obs = b.critic_obs,
                    .actions = b.actions,
                    .action_mean = b.action_mean,
                    .action_std = b.action_std,
                    .log_prob = b.log_prob,
                    .value = b.value,
                    .reward = b.reward,
                    .failure = b.failure,
                    .timeout = b.timeout,
                    .diverged = b.diverged,
                    .role = b.role,
                    .clip = b.clip,
                    .bin = b.bin,
                    .policy_version = b.policy_version};
  EXPECT_DEATH(s.Add(0, bad_obs), "actor_obs is 6 x 3, want 5 x 3");
  EXPECT_DEATH(s.Add(kSteps, b), "step 4 outside \\[0, 4\\)");
  std::vector<int32_t> short_bins = {1, 2};
  b.bin = short_bins;
  EXPECT_DEATH(s.Add(0, b), "bin has 2 entries, want 3");
  const Eigen::VectorXf two = Eigen::VectorXf::Zero(2);
  EXPECT_DEATH(s.SetLastValues(two), "last_values has 2 entries, want 3");
}

TEST(RolloutStorageTest, BadRoleAborts) {
  RolloutStorage s(kEnvs, kSteps, kObs, kCritic, kAct);
  StepData d(0);
  d.role[1] = 7;
  EXPECT_DEATH(s.Add(0, d.Batch()), "role 7 of env 1 is not a Role");
}

}  // namespace
}  // namespace rgmt::learner
