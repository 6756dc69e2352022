#include "learner/pace.h"

#include <algorithm>
#include <cmath>

namespace rgmt::learner {
RoleCounts CountRoleSamples(std::span<const uint8_t> roles, std::span<const uint8_t> valid) {
  RGMT_CHECK(valid.empty() || valid.size() == roles.size())
      << "valid has " << valid.size() << " entries, roles " << roles.size();
  RoleCounts c;
  for (size_t i = 0; i < roles.size(); ++i) {
    if (!valid.empty() && valid[i] == 0) continue;
    if (roles[i] == static_cast<uint8_t>(Role::kAcquisition)) {
      ++c.acquisition;
    } else if (roles[i] == static_cast<uint8_t>(Role::kConsolidation)) {
      ++c.consolidation;
    }
  }
  return c;
}

PaceOptions PaceOptions::FromConfig(const config::PaceConfig& pace) {
  return PaceOptions{.beta = pace.beta(),
                     .rho_ref = pace.rho_ref(),
                     .lambda_base = pace.lambda_base(),
                     .kappa = pace.kappa(),
                     .lambda_max = pace.lambda_max(),
                     .fixed_lambda = pace.fixed_lambda_con()};
}

Status PaceOptions::Validate() const {
  if (!(beta >= 0.0 && beta < 1.0)) {
    return InvalidArgumentError("pace: beta (" + std::to_string(beta) + ") must be in [0, 1)");
  }
  if (!(rho_ref >= 0.0 && rho_ref <= 1.0)) {
    return InvalidArgumentError("pace: rho_ref (" + std::to_string(rho_ref) +
                                ") must be in [0, 1]");
  }
  if (!(lambda_base >= 0.0 && kappa >= 0.0 && lambda_max >= 0.0 && fixed_lambda >= 0.0)) {
    return InvalidArgumentError(
        "pace: lambda_base, kappa, lambda_max and fixed_lambda must be "
        ">= 0");
  }
  return OkStatus();
}

ConsolidationWeight::ConsolidationWeight(const PaceOptions& options, LambdaMode mode)
    : options_(options), mode_(mode), rho_(options.rho_ref), rho_bar_(options.rho_ref) {
  lambda_ = Lambda();
}

double ConsolidationWeight::Update(const RoleCounts& counts) {
  const int64_t total = counts.acquisition + counts.consolidation;
  if (total > 0) {
    rho_ = static_cast<double>(counts.acquisition) / static_cast<double>(total);
    rho_bar_ = options_.beta * rho_bar_ + (1.0 - options_.beta) * rho_;
  }
  ++updates_;
  lambda_ = Lambda();
  return lambda_;
}

double ConsolidationWeight::Lambda() const {
  switch (mode_) {
    case LambdaMode::kOff:
      return 0.0;
    case LambdaMode::kFixed:
      return options_.fixed_lambda;
    case LambdaMode::kAdaptive:
      return std::min(
          options_.lambda_max,
          options_.lambda_base + options_.kappa * std::max(0.0, rho_bar_ - options_.rho_ref));
  }
  return 0.0;
}

void ConsolidationWeight::Restore(double rho, double rho_bar, int64_t updates) {
  rho_ = rho;
  rho_bar_ = rho_bar;
  updates_ = updates;
  lambda_ = Lambda();
}

}  // namespace rgmt::learner
