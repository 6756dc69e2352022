// PACE (Sec. "PACE"): the acquisition/consolidation env split, the progress-adaptive
// consolidation weight lambda_con, and what each of the paper's variants switches on.
//
// Valid samples. rho = N_A / (N_A + N_C) counts, per update, the valid transitions of each
// role. A transition is valid when it was collected while its episode was alive; by default
// that is every stored transition (CountRoleSamples with an empty mask). That reading makes
// rho move only if the environment stores nothing for an env between its termination and its
// reset; with an immediate auto-reset every env stores exactly T transitions and rho == the
// realised xi. A trainer with another notion of validity passes its own mask.
#ifndef RGMT_LEARNER_PACE_H_
#define RGMT_LEARNER_PACE_H_

#include <cstdint>
#include <span>
#include <string>

#include "common/util/status.h"
#include "learner/rollout_storage.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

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
  config::Variant variant = config::VARIANT_UNSET;  // the variant these settings are for
  bool init_from_base = false;                      // start from pi_base (every Stage II variant)
  bool has_consolidation_envs = false;              // a 1 - xi share of envs consolidates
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
StatusOr<VariantSettings> SettingsForVariant(config::Variant variant,
                                             const config::PaceConfig& pace);

// Env counts of each role for `num_envs` envs: acquisition = round(xi * num_envs) clamped
// to [0, num_envs] (so xi = 0.8 of 64 envs gives 51 + 13).
struct EnvSplit {
  int acquisition = 0;
  int consolidation = 0;
};
EnvSplit SplitEnvs(int num_envs, double xi);

// Valid samples of one update per role.
struct RoleCounts {
  int64_t acquisition = 0;
  int64_t consolidation = 0;
};
// Counts roles[i] over the i with valid[i] != 0 (every i when valid is empty).
RoleCounts CountRoleSamples(std::span<const uint8_t> roles, std::span<const uint8_t> valid = {});

struct PaceOptions {
  double beta = 0.99;         // EMA factor of rho_bar
  double rho_ref = 0.6;       // reference ratio, and rho_bar's initial value
  double lambda_base = 0.3;   // lambda_con at or below rho_ref
  double kappa = 5.0;         // gain above rho_ref
  double lambda_max = 1.0;    // cap of lambda_con
  double fixed_lambda = 0.5;  // lambda_con of LambdaMode::kFixed
  // Reads the pace section.
  static PaceOptions FromConfig(const config::PaceConfig& pace);
  // kInvalidArgument unless beta in [0, 1), rho_ref in [0, 1], the rest >= 0.
  Status Validate() const;
};

// rho_bar and lambda_con across updates. Not thread-safe.
class ConsolidationWeight {
 public:
  ConsolidationWeight(const PaceOptions& options, LambdaMode mode);
  // Folds this update's counts into rho_bar and returns the new lambda_con. With no samples
  // at all rho is undefined: rho_bar stays and lambda_con is recomputed from it.
  double Update(const RoleCounts& counts);
  double rho() const { return rho_; }          // last rho (rho_ref before any update)
  double rho_bar() const { return rho_bar_; }  // EMA of rho
  double lambda() const { return lambda_; }    // current lambda_con
  int64_t updates() const { return updates_; }
  // Restores checkpointed state (rho, rho_bar, update count); lambda_con is recomputed.
  void Restore(double rho, double rho_bar, int64_t updates);

 private:
  double Lambda() const;

  PaceOptions options_;
  LambdaMode mode_;
  double rho_;
  double rho_bar_;
  double lambda_;
  int64_t updates_ = 0;
};

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_PACE_H_
