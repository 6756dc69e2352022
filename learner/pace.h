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

#include "common/config/variant.h"
#include "common/util/status.h"
#include "learner/rollout_storage.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

// The variant settings live in common/config/variant.h (the coordinator and actors read
// them too); these names keep the learner's spelling.
using config::EnvSplit;
using config::LambdaMode;
using config::LambdaModeName;
using config::MotionSet;
using config::MotionSetName;
using config::SamplingMode;
using config::SamplingModeName;
using config::SettingsForVariant;
using config::SplitEnvs;
using config::VariantSettings;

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
