#include "learner/adaptive_kl.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rgmt::learner {

AdaptiveKlOptions AdaptiveKlOptions::FromConfig(const config::PpoConfig& ppo) {
  return AdaptiveKlOptions{.desired_kl = ppo.desired_kl(),
                           .lr_min = ppo.lr_min(),
                           .lr_max = ppo.lr_max(),
                           .factor = ppo.lr_factor()};
}

Status AdaptiveKlOptions::Validate() const {
  if (!(desired_kl > 0.0)) {
    return InvalidArgumentError("adaptive_kl: desired_kl (" + std::to_string(desired_kl) +
                                ") must be > 0");
  }
  if (!(lr_min > 0.0 && lr_min <= lr_max)) {
    return InvalidArgumentError("adaptive_kl: lr_min (" + std::to_string(lr_min) +
                                ") must be > 0 and <= lr_max (" + std::to_string(lr_max) + ")");
  }
  if (!(factor > 1.0)) {
    return InvalidArgumentError("adaptive_kl: factor (" + std::to_string(factor) + ") must be > 1");
  }
  return OkStatus();
}

double AdaptiveKlStep(double lr, double kl, const AdaptiveKlOptions& options) {
  if (kl > 2.0 * options.desired_kl) return std::max(options.lr_min, lr / options.factor);
  if (kl < 0.5 * options.desired_kl && kl > 0.0) {
    return std::min(options.lr_max, lr * options.factor);
  }
  return lr;
}

double GaussianKl(const Eigen::Ref<const Eigen::MatrixXf>& old_mean,
                  const Eigen::Ref<const Eigen::MatrixXf>& old_std,
                  const Eigen::Ref<const Eigen::MatrixXf>& new_mean,
                  const Eigen::Ref<const Eigen::MatrixXf>& new_std) {
  const Eigen::Index d = old_mean.rows();
  const Eigen::Index b = old_mean.cols();
  for (const auto* m : {&old_std, &new_mean, &new_std}) {
    RGMT_CHECK(m->rows() == d && m->cols() == b)
        << "shape " << m->rows() << " x " << m->cols() << " != old_mean's " << d << " x " << b;
  }
  if (b == 0) return 0.0;
  double total = 0.0;
  for (Eigen::Index c = 0; c < b; ++c) {
    for (Eigen::Index j = 0; j < d; ++j) {
      const double so = old_std(j, c);
      const double sn = new_std(j, c);
      const double dm = static_cast<double>(old_mean(j, c)) - new_mean(j, c);
      total += std::log(sn / so + 1e-5) + (so * so + dm * dm) / (2.0 * sn * sn) - 0.5;
    }
  }
  return total / static_cast<double>(b);
}

}  // namespace rgmt::learner
