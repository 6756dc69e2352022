// Adam (Kingma & Ba 2015) over one flat parameter vector, as torch.optim.Adam (no weight
// decay, no amsgrad), and global gradient-norm clipping as torch.nn.utils.clip_grad_norm_.
// Element-wise and parallel over fixed blocks: the result does not depend on the thread count.
#ifndef RGMT_COMMON_NN_ADAM_H_
#define RGMT_COMMON_NN_ADAM_H_

#include <cstdint>
#include <vector>

#include "common/nn/types.h"
#include "common/util/status.h"

namespace rgmt::nn {

struct AdamOptions {
  double learning_rate = 1e-3;  // the paper's initial rate
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  int threads = 0;  // OpenMP threads for the update; 0 = all
};

class Adam {
 public:
  // For a parameter vector of `size` scalars; moments start at zero.
  Adam(Index size, const AdamOptions& options);

  Index size() const { return m_.size(); }
  double learning_rate() const { return options_.learning_rate; }
  void set_learning_rate(double lr) { options_.learning_rate = lr; }
  const AdamOptions& options() const { return options_; }
  // Steps taken so far (torch's state["step"]).
  int64_t step() const { return step_; }
  const Eigen::VectorXf& first_moment() const { return m_; }
  const Eigen::VectorXf& second_moment() const { return v_; }

  // One update: m = b1 m + (1 - b1) g, v = b2 v + (1 - b2) g^2,
  // params -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps).
  void Step(VecOut<float> params, const VecIn<float>& grads);
  // Restores a checkpointed state; kInvalidArgument if the sizes differ from size().
  Status Restore(const Eigen::VectorXf& m, const Eigen::VectorXf& v, int64_t step);

 private:
  AdamOptions options_;
  Eigen::VectorXf m_;
  Eigen::VectorXf v_;
  int64_t step_ = 0;
};

// The L2 norm of all gradient vectors together, accumulated in double over fixed blocks
// (deterministic for any thread count).
double GlobalNorm(const std::vector<VecOut<float>>& grads, int threads = 0);

// Scales every gradient by max_norm / (norm + 1e-6) when the global norm exceeds max_norm
// (torch.nn.utils.clip_grad_norm_); returns the norm before clipping.
double ClipGradNorm(const std::vector<VecOut<float>>& grads, double max_norm, int threads = 0);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_ADAM_H_
