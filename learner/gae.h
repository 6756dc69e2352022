// Generalized advantage estimation over a time-major rollout (transition i = t * E + e) and
// the plain (non-STAR) advantage normalisation.
//
// Episode ends. A failure is terminal: nothing is bootstrapped past it. A time-out is
// bootstrapped, then treated as terminal (rsl_rl's convention): the transition's reward
// becomes r_t + gamma * V_boot with V_boot = V(s_t), the stored value of the state the action
// was taken in (rsl_rl's approximation of the unobserved terminal state's value), or, when
// GaeInputs::timeout_values is given, that exact terminal value V(s_{t+1}). A diverged
// truncation (the simulator blew up and was reset) is handled exactly like a time-out and
// counted apart in GaeStats. A transition flagged both failed and timed out is a failure.
#ifndef RGMT_LEARNER_GAE_H_
#define RGMT_LEARNER_GAE_H_

#include <cstdint>
#include <span>

#include "common/util/status.h"
#include "learner/rollout_storage.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

struct GaeOptions {
  double gamma = 0.99;   // discount
  double lambda = 0.95;  // GAE lambda
  // Reads ppo.gamma and ppo.gae_lambda.
  static GaeOptions FromConfig(const config::PpoConfig& ppo);
  // kInvalidArgument unless both lie in [0, 1].
  Status Validate() const;
};

// Per-transition inputs, each num_envs * horizon entries in time-major order.
struct GaeInputs {
  int num_envs = 0;
  int horizon = 0;
  std::span<const float> rewards;
  std::span<const float> values;  // V(s_t)
  std::span<const uint8_t> failure;
  std::span<const uint8_t> timeout;
  std::span<const uint8_t> diverged;
  std::span<const float> last_values;  // V(s_T) per env (num_envs entries)
  // Optional exact bootstrap V(s_{t+1}) of time-out / diverged transitions; empty = V(s_t).
  std::span<const float> timeout_values;
};

// What the rollout held (each counted once per transition; failure wins over a time-out).
struct GaeStats {
  int64_t failures = 0;  // terminal, not bootstrapped
  int64_t timeouts = 0;  // bootstrapped time limits
  int64_t diverged = 0;  // bootstrapped diverged truncations
};

// A view of `storage`'s rewards, values, flags and last values (no copy).
GaeInputs GaeInputsFrom(const RolloutStorage& storage);

// Writes raw advantages A_t = R_t - V_t and returns R_t (num_envs * horizon each, time-major).
// Accumulates in double. Aborts (RGMT_CHECK) on any size mismatch.
GaeStats ComputeGae(const GaeInputs& in, const GaeOptions& options, std::span<float> advantages,
                    std::span<float> returns);

// Mean and standard deviation of a selection of values.
struct MomentStats {
  int64_t count = 0;
  double mean = 0.0;
  double std = 0.0;  // unbiased (N - 1), as torch.std; 0 when count <= 1
};

// Moments of values[i] over the i with mask[i] == select (all i when mask is empty).
MomentStats Moments(std::span<const float> values, std::span<const uint8_t> mask, uint8_t select);

// out[i] = (values[i] - mean) / (std + eps) over the selected i (rsl_rl's whole-buffer
// normalisation when STAR is off); other entries of out are left as they are. A selection
// of one value normalises to 0. Returns the moments used.
MomentStats NormalizeAdvantages(std::span<const float> values, std::span<const uint8_t> mask,
                                uint8_t select, double eps, std::span<float> out);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_GAE_H_
