#include "common/config/variant.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/util/log.h"

namespace rgmt::config {
namespace {

// Every PACE-split variant: acquisition on D_c (adaptive), consolidation on D_m (uniform).
VariantSettings PaceSplit(Variant variant, const PaceConfig& pace) {
  VariantSettings s;
  s.variant = variant;
  s.init_from_base = true;
  s.acquisition_fraction = pace.xi();
  s.has_consolidation_envs = pace.xi() < 1.0;
  s.acquisition_set = MotionSet::kChallenging;
  s.acquisition_sampling = SamplingMode::kAdaptive;
  if (s.has_consolidation_envs) {
    s.consolidation_set = MotionSet::kMastered;
    s.consolidation_sampling = SamplingMode::kUniform;
  }
  s.lambda_mode = LambdaMode::kAdaptive;
  s.needs_reference_policy = s.has_consolidation_envs;
  s.use_star = true;
  return s;
}

// Every env acquires with plain PPO on `set`; no consolidation, no STAR.
VariantSettings AllAcquisition(Variant variant, MotionSet set, bool init_from_base) {
  VariantSettings s;
  s.variant = variant;
  s.init_from_base = init_from_base;
  s.acquisition_set = set;
  return s;
}

}  // namespace

const char* MotionSetName(MotionSet set) {
  switch (set) {
    case MotionSet::kNone:
      return "none";
    case MotionSet::kFull:
      return "d";
    case MotionSet::kMastered:
      return "d_m";
    case MotionSet::kChallenging:
      return "d_c";
    case MotionSet::kMasteredAndChallenging:
      return "d_m+d_c";
  }
  return "?";
}

const char* SamplingModeName(SamplingMode mode) {
  switch (mode) {
    case SamplingMode::kNone:
      return "none";
    case SamplingMode::kAdaptive:
      return "adaptive";
    case SamplingMode::kUniform:
      return "uniform";
  }
  return "?";
}

const char* LambdaModeName(LambdaMode mode) {
  switch (mode) {
    case LambdaMode::kOff:
      return "off";
    case LambdaMode::kFixed:
      return "fixed";
    case LambdaMode::kAdaptive:
      return "adaptive";
  }
  return "?";
}

// Readings of Sec. "Ablation and Analysis":
//  STAGE1: the generalist run, from scratch, every env on the whole library D, adaptive.
//  FINE_TUNING: from pi_base, "directly optimized over the full set of highly dynamic
//    motions without ... our Stage II" methods: every env on D_c with the Stage I adaptive
//    sampling, no split, no L_con, no STAR.
//  MIXED_TRAINING: from pi_base, D_m and D_c combined, "only with the PPO objective": every
//    env acquires on D_m union D_c (adaptive), no split, no L_con, no STAR.
//  NO_LCON: the PACE split kept (consolidation envs still run D_m uniformly, their samples
//    count in rho but feed no loss), lambda_con = 0; STAR kept.
//  FIXED_LAMBDA: "retains the complete mechanism" with lambda_con = pace.fixed_lambda_con.
//  NO_STAR: PACE with adaptive lambda_con, plain PPO normalisation and mini-batches.
//  FULL: PACE + STAR.
StatusOr<VariantSettings> SettingsForVariant(Variant variant, const PaceConfig& pace) {
  switch (variant) {
    case STAGE1:
      return AllAcquisition(variant, MotionSet::kFull, false);
    case FINE_TUNING:
      return AllAcquisition(variant, MotionSet::kChallenging, true);
    case MIXED_TRAINING:
      return AllAcquisition(variant, MotionSet::kMasteredAndChallenging, true);
    case NO_LCON: {
      VariantSettings s = PaceSplit(variant, pace);
      s.lambda_mode = LambdaMode::kOff;
      s.needs_reference_policy = false;
      return s;
    }
    case FIXED_LAMBDA: {
      VariantSettings s = PaceSplit(variant, pace);
      s.lambda_mode = LambdaMode::kFixed;
      s.fixed_lambda_con = pace.fixed_lambda_con();
      return s;
    }
    case NO_STAR: {
      VariantSettings s = PaceSplit(variant, pace);
      s.use_star = false;
      return s;
    }
    case FULL:
      return PaceSplit(variant, pace);
    default:
      break;
  }
  return InvalidArgumentError("variant (" + std::to_string(static_cast<int>(variant)) +
                              ") must be one of STAGE1, FINE_TUNING, MIXED_TRAINING, NO_LCON, "
                              "FIXED_LAMBDA, NO_STAR, FULL");
}

EnvSplit SplitEnvs(int num_envs, double xi) {
  RGMT_CHECK(num_envs >= 0 && xi >= 0.0 && xi <= 1.0)
      << "num_envs " << num_envs << " must be >= 0 and xi " << xi << " in [0, 1]";
  const long long a = std::llround(xi * num_envs);
  const int acquisition = static_cast<int>(std::clamp<long long>(a, 0, num_envs));
  return EnvSplit{.acquisition = acquisition, .consolidation = num_envs - acquisition};
}

}  // namespace rgmt::config
