#include "learner/adaptive_kl.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace rgmt::learner {
namespace {

TEST(AdaptiveKlTest, ScheduleOverAKlSequence) {
  // Target 0.01: > 0.02 divides by 1.5, in (0, 0.005) multiplies, else keeps.
  AdaptiveKlSchedule s(1e-3, AdaptiveKlOptions{});
  EXPECT_DOUBLE_EQ(s.Update(0.03), 1e-3 / 1.5);
  EXPECT_DOUBLE_EQ(s.Update(0.015), 1e-3 / 1.5);
  EXPECT_DOUBLE_EQ(s.Update(0.004), 1e-3);
  EXPECT_DOUBLE_EQ(s.Update(0.0), 1e-3);   // rsl_rl's kl > 0 guard
  EXPECT_DOUBLE_EQ(s.Update(0.02), 1e-3);  // the bounds themselves keep the rate
  EXPECT_DOUBLE_EQ(s.Update(0.005), 1e-3);
  EXPECT_DOUBLE_EQ(s.Update(std::numeric_limits<double>::quiet_NaN()), 1e-3);
}

TEST(AdaptiveKlTest, ClampsAtTheBounds) {
  AdaptiveKlSchedule s(1e-3, AdaptiveKlOptions{});
  // 1e-3 / 1.5^11 = 1.156e-5 is still above 1e-5; the 12th step (7.7e-6) clamps.
  for (int i = 0; i < 11; ++i) s.Update(1.0);
  EXPECT_NEAR(s.lr(), 1e-3 / std::pow(1.5, 11), 1e-15);
  EXPECT_DOUBLE_EQ(s.Update(1.0), 1e-5);
  EXPECT_DOUBLE_EQ(s.Update(1.0), 1e-5);
  // 1e-5 * 1.5^17 = 9.85e-3 is below 1e-2; the 18th step (1.48e-2) clamps.
  for (int i = 0; i < 17; ++i) s.Update(1e-4);
  EXPECT_NEAR(s.lr(), 1e-5 * std::pow(1.5, 17), 1e-12);
  EXPECT_DOUBLE_EQ(s.Update(1e-4), 1e-2);
  EXPECT_DOUBLE_EQ(s.Update(1e-4), 1e-2);
}

TEST(AdaptiveKlTest, OptionsFromConfigAndValidate) {
  config::PpoConfig ppo;
  const AdaptiveKlOptions o = AdaptiveKlOptions::FromConfig(ppo);
  EXPECT_DOUBLE_EQ(o.desired_kl, 0.01);
  EXPECT_DOUBLE_EQ(o.lr_min, 1e-5);
  EXPECT_DOUBLE_EQ(o.lr_max, 1e-2);
  EXPECT_DOUBLE_EQ(o.factor, 1.5);
  EXPECT_TRUE(o.Validate().ok());
  AdaptiveKlOptions bad = o;
  bad.lr_min = 0.1;
  EXPECT_NE(bad.Validate().message().find("lr_min (0.1"), std::string::npos);
}

TEST(GaussianKlTest, SumOverDimsMeanOverBatch) {
  // 2 dims x 2 samples. Sample 0 identical (each dim log(1 + 1e-5)); sample 1 dim 0:
  // old N(0, 1), new N(1, 2^2): log(2 + 1e-5) + (1 + 1) / 8 - 0.5; dim 1: old N(0.5, 0.5^2),
  // new N(0.5, 1): log(2 + 1e-5) + 0.25 / 2 - 0.5.
  Eigen::MatrixXf old_mean(2, 2), old_std(2, 2), new_mean(2, 2), new_std(2, 2);
  old_mean << 0, 0, 0, 0.5;
  old_std << 1, 1, 1, 0.5;
  new_mean << 0, 1, 0, 0.5;
  new_std << 1, 2, 1, 1;
  const double same = std::log(1.0 + 1e-5);
  const double s1 = (std::log(2.0 + 1e-5) + 0.25 - 0.5) + (std::log(2.0 + 1e-5) + 0.125 - 0.5);
  EXPECT_NEAR(GaussianKl(old_mean, old_std, new_mean, new_std), (2 * same + s1) / 2, 1e-7);
  // Without the 1e-5 the first sample's KL is 0 and sample 1 is log 4 - 0.625.
  EXPECT_NEAR(GaussianKl(old_mean, old_std, new_mean, new_std), (std::log(4.0) - 0.625) / 2, 2e-5);
}

TEST(GaussianKlTest, ShapeMismatchAborts) {
  Eigen::MatrixXf a = Eigen::MatrixXf::Ones(2, 3);
  Eigen::MatrixXf b = Eigen::MatrixXf::Ones(2, 2);
  EXPECT_DEATH(GaussianKl(a, a, b, a), "shape 2 x 2 != old_mean's 2 x 3");
}

}  // namespace
}  // namespace rgmt::learner
