// What each of the paper's variants switches on (Sec. "Ablation and Analysis"), and the
// PACE env split (Sec. "Environment Allocation"). Read by the coordinator (which motion sets
// and sampling), the actors (how many envs of each role) and the learner (which losses).
#ifndef RGMT_COMMON_CONFIG_VARIANT_H_
#define RGMT_COMMON_CONFIG_VARIANT_H_

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::config {

// A motion set a role samples from (Sec. "Motion Stratification").
enum class MotionSet {
  kNone,                    // the role has no envs
  kFull,                    // D, the whole library
  kMastered,                // D_m
  kChallenging,             // D_c
  kMasteredAndChallenging,  // D_m union D_c
};

// How a role picks its reference start (Sec. "Adaptive Motion Sampling").
enum class SamplingMode {
  kNone,      // the role has no envs
  kAdaptive,  // failure-driven bin sampling
  kUniform,   // uniform over the set
};

// How lambda_con is set.
enum class LambdaMode {
  kOff,       // no L_con term (lambda_con = 0)
  kFixed,     // pace.fixed_lambda_con
  kAdaptive,  // min(lambda_max, lambda_base + kappa * max(0, rho_bar - rho_ref))
};

// Lowercase names for logs and JSON ("d_m+d_c", "adaptive", "fixed").
const char* MotionSetName(MotionSet set);
const char* SamplingModeName(SamplingMode mode);
const char* LambdaModeName(LambdaMode mode);

// What one variant of the paper switches on.
struct VariantSettings {
  Variant variant = VARIANT_UNSET;               // the variant these settings are for
  bool init_from_base = false;                   // start from pi_base (every Stage II variant)
  bool has_consolidation_envs = false;           // a 1 - xi share of envs consolidates
  double acquisition_fraction = 1.0;             // xi actually used: 1 without consolidation envs
  MotionSet acquisition_set = MotionSet::kFull;  // what acquisition envs track
  SamplingMode acquisition_sampling = SamplingMode::kAdaptive;
  MotionSet consolidation_set = MotionSet::kNone;  // what consolidation envs track
  SamplingMode consolidation_sampling = SamplingMode::kNone;
  LambdaMode lambda_mode = LambdaMode::kOff;  // how lambda_con is set
  double fixed_lambda_con = 0.0;              // lambda_con under kFixed, else unused
  bool needs_reference_policy = false;        // L_con needs the frozen pi_ref
  bool use_star = false;                      // STAR normalisation and mixed mini-batches
};

// The settings of `variant` (see pace.cc for the reading of each). kInvalidArgument for
// VARIANT_UNSET or an unknown value.
StatusOr<VariantSettings> SettingsForVariant(Variant variant, const PaceConfig& pace);

// Env counts of each role for `num_envs` envs: acquisition = round(xi * num_envs) clamped
// to [0, num_envs] (so xi = 0.8 of 64 envs gives 51 + 13).
struct EnvSplit {
  int acquisition = 0;
  int consolidation = 0;
};
EnvSplit SplitEnvs(int num_envs, double xi);

}  // namespace rgmt::config

#endif  // RGMT_COMMON_CONFIG_VARIANT_H_
