#include "learner/gae.h"

#include <cmath>
#include <string>

namespace rgmt::learner {
namespace {

template <typename T>
void CheckSize(std::span<T> s, size_t n, const char* name) {
  RGMT_CHECK(s.size() == n) << name << " has " << s.size() << " entries, want " << n;
}

}  // namespace

GaeOptions GaeOptions::FromConfig(const config::PpoConfig& ppo) {
  return GaeOptions{.gamma = ppo.gamma(), .lambda = ppo.gae_lambda()};
}

Status GaeOptions::Validate() const {
  if (!(gamma >= 0.0 && gamma <= 1.0)) {
    return InvalidArgumentError("gae: gamma (" + std::to_string(gamma) + ") must be in [0, 1]");
  }
  if (!(lambda >= 0.0 && lambda <= 1.0)) {
    return InvalidArgumentError("gae: lambda (" + std::to_string(lambda) + ") must be in [0, 1]");
  }
  return OkStatus();
}

GaeInputs GaeInputsFrom(const RolloutStorage& storage) {
  return GaeInputs{.num_envs = storage.num_envs(),
                   .horizon = storage.horizon(),
                   .rewards = storage.rewards(),
                   .values = storage.values(),
                   .failure = storage.failure(),
                   .timeout = storage.timeout(),
                   .diverged = storage.diverged(),
                   .last_values = storage.last_values(),
                   .timeout_values = {}};
}

GaeStats ComputeGae(const GaeInputs& in, const GaeOptions& options, std::span<float> advantages,
                    std::span<float> returns) {
  RGMT_CHECK(in.num_envs >= 1 && in.horizon >= 1)
      << "num_envs " << in.num_envs << ", horizon " << in.horizon << " must be >= 1";
  const auto e_count = static_cast<size_t>(in.num_envs);
  const size_t n = e_count * static_cast<size_t>(in.horizon);
  CheckSize(in.rewards, n, "rewards");
  CheckSize(in.values, n, "values");
  CheckSize(in.failure, n, "failure");
  CheckSize(in.timeout, n, "timeout");
  CheckSize(in.diverged, n, "diverged");
  CheckSize(in.last_values, e_count, "last_values");
  if (!in.timeout_values.empty()) CheckSize(in.timeout_values, n, "timeout_values");
  CheckSize(advantages, n, "advantages");
  CheckSize(returns, n, "returns");

  GaeStats stats;
  const double gamma = options.gamma;
  const double gl = options.gamma * options.lambda;
  for (size_t env = 0; env < e_count; ++env) {
    double next_value = in.last_values[env];
    double next_advantage = 0.0;
    for (int t = in.horizon - 1; t >= 0; --t) {
      const size_t i = static_cast<size_t>(t) * e_count + env;
      const bool failed = in.failure[i] != 0;
      const bool truncated = !failed && (in.timeout[i] != 0 || in.diverged[i] != 0);
      const double value = in.values[i];
      double reward = in.rewards[i];
      if (failed) {
        ++stats.failures;
      } else if (truncated) {
        // diverged is counted apart only when it is not also a time-out
        if (in.timeout[i] != 0) {
          ++stats.timeouts;
        } else {
          ++stats.diverged;
        }
        const double boot = in.timeout_values.empty() ? value : in.timeout_values[i];
        reward += gamma * boot;
      }
      const double not_done = (failed || truncated) ? 0.0 : 1.0;
      const double delta = reward + not_done * gamma * next_value - value;
      const double advantage = delta + not_done * gl * next_advantage;
      advantages[i] = static_cast<float>(advantage);
      returns[i] = static_cast<float>(advantage + value);
      next_value = value;
      next_advantage = advantage;
    }
  }
  return stats;
}

MomentStats Moments(std::span<const float> values, std::span<const uint8_t> mask, uint8_t select) {
  RGMT_CHECK(mask.empty() || mask.size() == values.size())
      << "mask has " << mask.size() << " entries, values " << values.size();
  MomentStats m;
  double sum = 0.0;
  for (size_t i = 0; i < values.size(); ++i) {
    if (!mask.empty() && mask[i] != select) continue;
    ++m.count;
    sum += values[i];
  }
  if (m.count == 0) return m;
  m.mean = sum / static_cast<double>(m.count);
  if (m.count == 1) return m;
  double ss = 0.0;
  for (size_t i = 0; i < values.size(); ++i) {
    if (!mask.empty() && mask[i] != select) continue;
    const double d = values[i] - m.mean;
    ss += d * d;
  }
  m.std = std::sqrt(ss / static_cast<double>(m.count - 1));
  return m;
}

MomentStats NormalizeAdvantages(std::span<const float> values, std::span<const uint8_t> mask,
                                uint8_t select, double eps, std::span<float> out) {
  RGMT_CHECK(out.size() == values.size())
      << "out has " << out.size() << " entries, values " << values.size();
  const MomentStats m = Moments(values, mask, select);
  const double scale = 1.0 / (m.std + eps);
  for (size_t i = 0; i < values.size(); ++i) {
    if (!mask.empty() && mask[i] != select) continue;
    out[i] = static_cast<float>((values[i] - m.mean) * scale);
  }
  return m;
}

}  // namespace rgmt::learner
