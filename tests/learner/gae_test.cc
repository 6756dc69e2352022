#include "learner/gae.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rgmt::learner {
namespace {

// 3 envs x 5 steps, time-major (i = t * 3 + e), built from per-env rows.
struct Rollout {
  static constexpr int kEnvs = 3;
  static constexpr int kSteps = 5;
  std::vector<float> rewards = std::vector<float>(15);
  std::vector<float> values = std::vector<float>(15);
  std::vector<uint8_t> failure = std::vector<uint8_t>(15, 0);
  std::vector<uint8_t> timeout = std::vector<uint8_t>(15, 0);
  std::vector<uint8_t> diverged = std::vector<uint8_t>(15, 0);
  std::vector<float> last_values = std::vector<float>(3);
  std::vector<float> advantages = std::vector<float>(15);
  std::vector<float> returns = std::vector<float>(15);

  void SetEnv(int e, std::vector<float> r, std::vector<float> v, float last) {
    for (int t = 0; t < kSteps; ++t) {
      rewards[t * kEnvs + e] = r[t];
      values[t * kEnvs + e] = v[t];
    }
    last_values[e] = last;
  }
  GaeInputs Inputs() const {
    return GaeInputs{.num_envs = kEnvs,
                     .horizon = kSteps,
                     .rewards = rewards,
                     .values = values,
                     .failure = failure,
                     .timeout = timeout,
                     .diverged = diverged,
                     .last_values = last_values,
                     .timeout_values = {}};
  }
  float A(int t, int e) const { return advantages[t * kEnvs + e]; }
  float R(int t, int e) const { return returns[t * kEnvs + e]; }
};

// env 0: no episode end; env 1: failure at t = 2; env 2: time-out at t = 1.
Rollout HandRollout() {
  Rollout r;
  r.SetEnv(0, {1, 1, 1, 1, 1}, {0, 0, 0, 0, 0}, 4);
  r.SetEnv(1, {1, 1, 1, 1, 1}, {1, 2, 3, 4, 5}, 6);
  r.SetEnv(2, {1, 0, 1, 0, 1}, {2, 2, 2, 2, 2}, 8);
  r.failure[2 * 3 + 1] = 1;
  r.timeout[1 * 3 + 2] = 1;
  return r;
}

TEST(GaeTest, TimeOutAndFailureByHand) {
  // gamma = lambda = 0.5 (gamma * lambda = 0.25) keeps every number exact in binary.
  Rollout r = HandRollout();
  const GaeStats stats =
      ComputeGae(r.Inputs(), {.gamma = 0.5, .lambda = 0.5}, r.advantages, r.returns);
  EXPECT_EQ(stats.failures, 1);
  EXPECT_EQ(stats.timeouts, 1);
  EXPECT_EQ(stats.diverged, 0);
  // env 0: delta_4 = 1 + 0.5 * 4 - 0 = 3, delta_t<4 = 1; A_t = delta_t + 0.25 A_{t+1}:
  // A = 1.33984375, 1.359375, 1.4375, 1.75, 3; R = A (V = 0).
  const float a0[] = {1.33984375f, 1.359375f, 1.4375f, 1.75f, 3.0f};
  // env 1: delta_4 = 1 + 3 - 5 = -1; delta_3 = 1 + 2.5 - 4 = -0.5, A_3 = -0.5 - 0.25 = -0.75;
  // t = 2 fails: delta_2 = 1 - 3 = -2, A_2 = -2 (nothing carried from t = 3);
  // delta_1 = 1 + 1.5 - 2 = 0.5, A_1 = 0.5 - 0.5 = 0; delta_0 = 1 + 1 - 1 = 1, A_0 = 1.
  const float a1[] = {1.0f, 0.0f, -2.0f, -0.75f, -1.0f};
  const float r1[] = {2.0f, 2.0f, 1.0f, 3.25f, 4.0f};
  // env 2: delta_4 = 1 + 4 - 2 = 3; delta_3 = 0 + 1 - 2 = -1, A_3 = -1 + 0.75 = -0.25;
  // delta_2 = 1 + 1 - 2 = 0, A_2 = -0.0625; t = 1 times out: r_1 = 0 + 0.5 * V(s_1) = 1,
  // terminal: delta_1 = 1 - 2 = -1 = A_1; delta_0 = 1 + 1 - 2 = 0, A_0 = -0.25.
  const float a2[] = {-0.25f, -1.0f, -0.0625f, -0.25f, 3.0f};
  const float r2[] = {1.75f, 1.0f, 1.9375f, 1.75f, 5.0f};
  for (int t = 0; t < 5; ++t) {
    EXPECT_FLOAT_EQ(r.A(t, 0), a0[t]) << "t " << t;
    EXPECT_FLOAT_EQ(r.R(t, 0), a0[t]) << "t " << t;
    EXPECT_FLOAT_EQ(r.A(t, 1), a1[t]) << "t " << t;
    EXPECT_FLOAT_EQ(r.R(t, 1), r1[t]) << "t " << t;
    EXPECT_FLOAT_EQ(r.A(t, 2), a2[t]) << "t " << t;
    EXPECT_FLOAT_EQ(r.R(t, 2), r2[t]) << "t " << t;
  }
}

TEST(GaeTest, ExactTimeoutValueReplacesVOfSt) {
  // Same rollout, terminal value 6 for env 2's time-out: r_1 = 0 + 0.5 * 6 = 3, A_1 = 1,
  // A_0 = 0 + 0.25 * 1 = 0.25; later steps unchanged.
  Rollout r = HandRollout();
  std::vector<float> terminal(15, 0.0f);
  terminal[1 * 3 + 2] = 6.0f;
  GaeInputs in = r.Inputs();
  in.timeout_values = terminal;
  ComputeGae(in, {.gamma = 0.5, .lambda = 0.5}, r.advantages, r.returns);
  EXPECT_FLOAT_EQ(r.A(1, 2), 1.0f);
  EXPECT_FLOAT_EQ(r.A(0, 2), 0.25f);
  EXPECT_FLOAT_EQ(r.R(1, 2), 3.0f);
  EXPECT_FLOAT_EQ(r.A(2, 2), -0.0625f);
}

TEST(GaeTest, DivergedIsBootstrappedLikeATimeOutAndCountedApart) {
  Rollout a = HandRollout();
  Rollout b = HandRollout();
  b.timeout[1 * 3 + 2] = 0;
  b.diverged[1 * 3 + 2] = 1;
  ComputeGae(a.Inputs(), {.gamma = 0.5, .lambda = 0.5}, a.advantages, a.returns);
  const GaeStats stats =
      ComputeGae(b.Inputs(), {.gamma = 0.5, .lambda = 0.5}, b.advantages, b.returns);
  EXPECT_EQ(a.advantages, b.advantages);
  EXPECT_EQ(stats.timeouts, 0);
  EXPECT_EQ(stats.diverged, 1);
}

TEST(GaeTest, FailureWinsOverTimeOut) {
  // env 1 fails at t = 2 and is also flagged timed out there: still no bootstrap.
  Rollout r = HandRollout();
  r.timeout[2 * 3 + 1] = 1;
  const GaeStats stats =
      ComputeGae(r.Inputs(), {.gamma = 0.5, .lambda = 0.5}, r.advantages, r.returns);
  EXPECT_FLOAT_EQ(r.A(2, 1), -2.0f);
  EXPECT_EQ(stats.failures, 1);
  EXPECT_EQ(stats.timeouts, 1);  // only env 2's
}

TEST(GaeTest, PaperParametersMatchTheForwardSumOfDeltas) {
  // Reference: A_t = sum_l (gamma lambda)^l delta_{t+l} up to the episode's end, with the
  // bootstrapped reward on a time-out; computed forwards, unlike ComputeGae.
  Rollout r = HandRollout();
  const double gamma = 0.99;
  const double lambda = 0.95;
  ComputeGae(r.Inputs(), {.gamma = gamma, .lambda = lambda}, r.advantages, r.returns);
  for (int e = 0; e < 3; ++e) {
    for (int t = 0; t < 5; ++t) {
      double expected = 0.0;
      double discount = 1.0;
      for (int s = t; s < 5; ++s) {
        const int i = s * 3 + e;
        const bool end = r.failure[i] || r.timeout[i];
        const double reward = r.rewards[i] + (r.timeout[i] ? gamma * r.values[i] : 0.0);
        const double next = end ? 0.0 : (s == 4 ? r.last_values[e] : r.values[i + 3]);
        expected += discount * (reward + gamma * next - r.values[i]);
        if (end) break;
        discount *= gamma * lambda;
      }
      EXPECT_NEAR(r.A(t, e), expected, 1e-5) << "t " << t << " env " << e;
      EXPECT_NEAR(r.R(t, e), expected + r.values[t * 3 + e], 1e-5);
    }
  }
}

TEST(GaeTest, OptionsFromConfigAndValidate) {
  config::PpoConfig ppo;
  const GaeOptions o = GaeOptions::FromConfig(ppo);
  EXPECT_DOUBLE_EQ(o.gamma, 0.99);
  EXPECT_DOUBLE_EQ(o.lambda, 0.95);
  EXPECT_TRUE(o.Validate().ok());
  const Status bad = GaeOptions{.gamma = 1.5, .lambda = 0.95}.Validate();
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("gamma (1.5"), std::string::npos) << bad.message();
}

TEST(GaeTest, SizeMismatchAborts) {
  Rollout r = HandRollout();
  std::vector<float> short_adv(14);
  EXPECT_DEATH(ComputeGae(r.Inputs(), {}, short_adv, r.returns), "advantages has 14 entries");
}

TEST(NormalizeTest, SelectedEntriesOnlyUnbiasedStd) {
  // Selected 1, 2, 3, 6: mean 3, unbiased var (4 + 1 + 0 + 9) / 3 = 14 / 3.
  const std::vector<float> v = {1, 100, 2, 3, 6};
  const std::vector<uint8_t> mask = {1, 0, 1, 1, 1};
  std::vector<float> out(5, -7.0f);
  const MomentStats m = NormalizeAdvantages(v, mask, 1, 0.0, out);
  EXPECT_EQ(m.count, 4);
  EXPECT_DOUBLE_EQ(m.mean, 3.0);
  EXPECT_NEAR(m.std, std::sqrt(14.0 / 3.0), 1e-12);
  EXPECT_NEAR(out[0], -2.0 / std::sqrt(14.0 / 3.0), 1e-6);
  EXPECT_FLOAT_EQ(out[1], -7.0f);  // untouched
  EXPECT_NEAR(out[4], 3.0 / std::sqrt(14.0 / 3.0), 1e-6);
}

TEST(NormalizeTest, SingleValueNormalisesToZero) {
  const std::vector<float> v = {5.0f};
  std::vector<float> out(1, 1.0f);
  const MomentStats m = NormalizeAdvantages(v, {}, 0, 1e-8, out);
  EXPECT_EQ(m.count, 1);
  EXPECT_DOUBLE_EQ(m.std, 0.0);
  EXPECT_FLOAT_EQ(out[0], 0.0f);
}

}  // namespace
}  // namespace rgmt::learner
