// rsl_rl's adaptive-KL learning-rate schedule and the KL between the rollout policy and the
// current one (diagonal Gaussians), as rsl_rl's PPO.update() computes them.
#ifndef RGMT_LEARNER_ADAPTIVE_KL_H_
#define RGMT_LEARNER_ADAPTIVE_KL_H_

#include <Eigen/Core>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

struct AdaptiveKlOptions {
  double desired_kl = 0.01;  // target KL
  double lr_min = 1e-5;      // lower bound of the learning rate
  double lr_max = 1e-2;      // upper bound of the learning rate
  double factor = 1.5;       // multiplicative step (> 1)
  // Reads ppo.desired_kl, ppo.lr_min, ppo.lr_max and ppo.lr_factor.
  static AdaptiveKlOptions FromConfig(const config::PpoConfig& ppo);
  // kInvalidArgument unless desired_kl > 0, 0 < lr_min <= lr_max and factor > 1.
  Status Validate() const;
};

// One schedule step: kl > 2 * desired: max(lr_min, lr / factor); 0 < kl < desired / 2:
// min(lr_max, lr * factor); otherwise lr. The kl > 0 guard is rsl_rl's (a KL of exactly 0,
// e.g. an empty batch, leaves lr alone). A NaN kl leaves lr alone.
double AdaptiveKlStep(double lr, double kl, const AdaptiveKlOptions& options);

// The learning rate carried across updates. Not thread-safe.
class AdaptiveKlSchedule {
 public:
  AdaptiveKlSchedule(double initial_lr, const AdaptiveKlOptions& options)
      : lr_(initial_lr), options_(options) {}
  // Applies AdaptiveKlStep to the current rate (rsl_rl calls it once per mini-batch).
  double Update(double kl) {
    lr_ = AdaptiveKlStep(lr_, kl, options_);
    return lr_;
  }
  double lr() const { return lr_; }
  // Restores a checkpointed rate.
  void set_lr(double lr) { lr_ = lr; }

 private:
  double lr_;
  AdaptiveKlOptions options_;
};

// Mean over the batch (columns) of the summed-over-action-dims KL(old || new):
//   sum_j log(s_new / s_old + 1e-5) + (s_old^2 + (m_old - m_new)^2) / (2 s_new^2) - 0.5
// with rsl_rl's 1e-5 inside the log. All four are action_dim x batch; aborts on a shape
// mismatch; 0 for an empty batch. Accumulates in double.
double GaussianKl(const Eigen::Ref<const Eigen::MatrixXf>& old_mean,
                  const Eigen::Ref<const Eigen::MatrixXf>& old_std,
                  const Eigen::Ref<const Eigen::MatrixXf>& new_mean,
                  const Eigen::Ref<const Eigen::MatrixXf>& new_std);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_ADAPTIVE_KL_H_
