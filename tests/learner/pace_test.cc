#include "learner/pace.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rgmt::learner {
namespace {

// Counts giving rho = a / 10.
RoleCounts Rho(int tenths) {
  return RoleCounts{.acquisition = tenths, .consolidation = 10 - tenths};
}

TEST(ConsolidationWeightTest, LambdaOverARhoSequenceByHand) {
  // beta 0.99, rho_ref 0.6, lambda_base 0.3, kappa 5, cap 1.
  ConsolidationWeight w(PaceOptions{}, LambdaMode::kAdaptive);
  EXPECT_DOUBLE_EQ(w.rho_bar(), 0.6);
  EXPECT_DOUBLE_EQ(w.lambda(), 0.3);
  // rho 0.5: rho_bar = 0.99 * 0.6 + 0.01 * 0.5 = 0.599 <= 0.6, lambda stays 0.3.
  EXPECT_NEAR(w.Update(Rho(5)), 0.3, 1e-12);
  EXPECT_NEAR(w.rho_bar(), 0.599, 1e-12);
  // rho 0.9: rho_bar = 0.99 * 0.599 + 0.009 = 0.60201, lambda = 0.3 + 5 * 0.00201 = 0.31005.
  EXPECT_NEAR(w.Update(Rho(9)), 0.31005, 1e-12);
  EXPECT_NEAR(w.rho_bar(), 0.60201, 1e-12);
  // rho 0.9: rho_bar = 0.99 * 0.60201 + 0.009 = 0.6049899, lambda = 0.3249495.
  EXPECT_NEAR(w.Update(Rho(9)), 0.3249495, 1e-12);
  // After m updates at 0.9 following the first: rho_bar = 0.9 - 0.301 * 0.99^m. lambda
  // reaches 1 at rho_bar >= 0.74, i.e. 0.99^m <= 0.16 / 0.301: m >= 62.87, so m = 63.
  for (int m = 3; m <= 62; ++m) w.Update(Rho(9));
  EXPECT_NEAR(w.rho_bar(), 0.9 - 0.301 * std::pow(0.99, 62), 1e-12);
  EXPECT_LT(w.lambda(), 1.0);
  EXPECT_NEAR(w.lambda(), 0.3 + 5 * (0.3 - 0.301 * std::pow(0.99, 62)), 1e-11);  // 0.99295
  EXPECT_DOUBLE_EQ(w.Update(Rho(9)), 1.0);
  EXPECT_DOUBLE_EQ(w.Update(Rho(9)), 1.0);
  EXPECT_EQ(w.updates(), 65);
}

TEST(ConsolidationWeightTest, NoSamplesKeepsRhoBar) {
  ConsolidationWeight w(PaceOptions{}, LambdaMode::kAdaptive);
  w.Update(Rho(9));
  const double before = w.rho_bar();
  w.Update(RoleCounts{});
  EXPECT_DOUBLE_EQ(w.rho_bar(), before);
}

TEST(ConsolidationWeightTest, FixedAndOffModesTrackRhoBarOnly) {
  ConsolidationWeight fixed(PaceOptions{}, LambdaMode::kFixed);
  ConsolidationWeight off(PaceOptions{}, LambdaMode::kOff);
  EXPECT_DOUBLE_EQ(fixed.lambda(), 0.5);
  EXPECT_DOUBLE_EQ(off.lambda(), 0.0);
  for (int i = 0; i < 100; ++i) {
    EXPECT_DOUBLE_EQ(fixed.Update(Rho(10)), 0.5);
    EXPECT_DOUBLE_EQ(off.Update(Rho(10)), 0.0);
  }
  EXPECT_GT(fixed.rho_bar(), 0.8);
}

TEST(PaceTest, CountRoleSamplesEveryStoredTransitionOrAMask) {
  const auto a = static_cast<uint8_t>(Role::kAcquisition);
  const auto c = static_cast<uint8_t>(Role::kConsolidation);
  const std::vector<uint8_t> roles = {a, a, c, a, c, a};
  RoleCounts all = CountRoleSamples(roles);
  EXPECT_EQ(all.acquisition, 4);
  EXPECT_EQ(all.consolidation, 2);
  const std::vector<uint8_t> valid = {1, 0, 1, 0, 1, 1};
  RoleCounts masked = CountRoleSamples(roles, valid);
  EXPECT_EQ(masked.acquisition, 2);
  EXPECT_EQ(masked.consolidation, 2);
}

TEST(PaceTest, SplitEnvs) {
  EXPECT_EQ(SplitEnvs(64, 0.8).acquisition, 51);
  EXPECT_EQ(SplitEnvs(64, 0.8).consolidation, 13);
  EXPECT_EQ(SplitEnvs(10, 0.8).acquisition, 8);
  EXPECT_EQ(SplitEnvs(10, 1.0).consolidation, 0);
  EXPECT_EQ(SplitEnvs(10, 0.0).acquisition, 0);
}

TEST(PaceTest, OptionsFromConfigAndValidate) {
  config::PaceConfig pace;
  const PaceOptions o = PaceOptions::FromConfig(pace);
  EXPECT_DOUBLE_EQ(o.beta, 0.99);
  EXPECT_DOUBLE_EQ(o.rho_ref, 0.6);
  EXPECT_DOUBLE_EQ(o.lambda_base, 0.3);
  EXPECT_DOUBLE_EQ(o.kappa, 5.0);
  EXPECT_DOUBLE_EQ(o.lambda_max, 1.0);
  EXPECT_DOUBLE_EQ(o.fixed_lambda, 0.5);
  EXPECT_TRUE(o.Validate().ok());
  PaceOptions bad = o;
  bad.beta = 1.0;
  EXPECT_NE(bad.Validate().message().find("beta (1.0"), std::string::npos);
}

VariantSettings Settings(config::Variant v) {
  StatusOr<VariantSettings> s = SettingsForVariant(v, config::PaceConfig());
  EXPECT_TRUE(s.ok()) << s.status().message();
  return s.ok() ? *s : VariantSettings{};
}

TEST(VariantTest, Stage1AllAcquisitionOnTheFullLibrary) {
  const VariantSettings s = Settings(config::STAGE1);
  EXPECT_FALSE(s.init_from_base);
  EXPECT_FALSE(s.has_consolidation_envs);
  EXPECT_DOUBLE_EQ(s.acquisition_fraction, 1.0);
  EXPECT_EQ(s.acquisition_set, MotionSet::kFull);
  EXPECT_EQ(s.acquisition_sampling, SamplingMode::kAdaptive);
  EXPECT_EQ(s.consolidation_set, MotionSet::kNone);
  EXPECT_EQ(s.lambda_mode, LambdaMode::kOff);
  EXPECT_FALSE(s.needs_reference_policy);
  EXPECT_FALSE(s.use_star);
}

TEST(VariantTest, FineTuningAndMixedTrainingArePlainPpoFromTheBase) {
  const VariantSettings ft = Settings(config::FINE_TUNING);
  EXPECT_TRUE(ft.init_from_base);
  EXPECT_FALSE(ft.has_consolidation_envs);
  EXPECT_EQ(ft.acquisition_set, MotionSet::kChallenging);
  EXPECT_EQ(ft.acquisition_sampling, SamplingMode::kAdaptive);
  EXPECT_EQ(ft.lambda_mode, LambdaMode::kOff);
  EXPECT_FALSE(ft.use_star);
  const VariantSettings mixed = Settings(config::MIXED_TRAINING);
  EXPECT_TRUE(mixed.init_from_base);
  EXPECT_FALSE(mixed.has_consolidation_envs);
  EXPECT_EQ(mixed.acquisition_set, MotionSet::kMasteredAndChallenging);
  EXPECT_STREQ(MotionSetName(mixed.acquisition_set), "d_m+d_c");
  EXPECT_EQ(mixed.lambda_mode, LambdaMode::kOff);
  EXPECT_FALSE(mixed.use_star);
}

TEST(VariantTest, PaceVariants) {
  for (config::Variant v : {config::NO_LCON, config::FIXED_LAMBDA, config::NO_STAR, config::FULL}) {
    const VariantSettings s = Settings(v);
    EXPECT_EQ(s.variant, v);
    EXPECT_TRUE(s.init_from_base);
    EXPECT_TRUE(s.has_consolidation_envs);
    EXPECT_DOUBLE_EQ(s.acquisition_fraction, 0.8);
    EXPECT_EQ(s.acquisition_set, MotionSet::kChallenging);
    EXPECT_EQ(s.acquisition_sampling, SamplingMode::kAdaptive);
    EXPECT_EQ(s.consolidation_set, MotionSet::kMastered);
    EXPECT_EQ(s.consolidation_sampling, SamplingMode::kUniform);
  }
  EXPECT_EQ(Settings(config::NO_LCON).lambda_mode, LambdaMode::kOff);
  EXPECT_FALSE(Settings(config::NO_LCON).needs_reference_policy);
  EXPECT_TRUE(Settings(config::NO_LCON).use_star);
  EXPECT_EQ(Settings(config::FIXED_LAMBDA).lambda_mode, LambdaMode::kFixed);
  EXPECT_DOUBLE_EQ(Settings(config::FIXED_LAMBDA).fixed_lambda_con, 0.5);
  EXPECT_TRUE(Settings(config::FIXED_LAMBDA).use_star);
  EXPECT_EQ(Settings(config::NO_STAR).lambda_mode, LambdaMode::kAdaptive);
  EXPECT_FALSE(Settings(config::NO_STAR).use_star);
  EXPECT_EQ(Settings(config::FULL).lambda_mode, LambdaMode::kAdaptive);
  EXPECT_TRUE(Settings(config::FULL).needs_reference_policy);
  EXPECT_TRUE(Settings(config::FULL).use_star);
}

TEST(VariantTest, XiOfOneLeavesNoConsolidationEnvs) {
  config::PaceConfig pace;
  pace.set_xi(1.0);
  StatusOr<VariantSettings> s = SettingsForVariant(config::FULL, pace);
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE(s->has_consolidation_envs);
  EXPECT_EQ(s->consolidation_set, MotionSet::kNone);
  EXPECT_FALSE(s->needs_reference_policy);
}

TEST(VariantTest, UnsetIsRejected) {
  StatusOr<VariantSettings> s = SettingsForVariant(config::VARIANT_UNSET, config::PaceConfig());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("variant (0) must be one of"), std::string::npos);
}

}  // namespace
}  // namespace rgmt::learner
