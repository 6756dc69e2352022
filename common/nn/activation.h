// Elementwise activations the config can name (rgmt.config.Activation): ELU (alpha 1, the
// paper's and rsl_rl's), ReLU, tanh, GELU (exact, erf form) and identity.
#ifndef RGMT_COMMON_NN_ACTIVATION_H_
#define RGMT_COMMON_NN_ACTIVATION_H_

#include "common/nn/types.h"
#include "proto/config.pb.h"

namespace rgmt::nn {

template <typename S>
class Activation {
 public:
  // CHECK-fails on ACTIVATION_UNSET.
  explicit Activation(config::Activation kind = config::ELU);

  config::Activation kind() const { return kind_; }
  // Whether Backward reads the input x (GELU); the others need only the output y.
  bool NeedsInput() const { return kind_ == config::GELU; }
  // y = f(x); y may be x itself (in place).
  void Forward(const MatIn<S>& x, MatOut<S> y) const;
  // dx = f'(x) * dy from the input x (may be empty unless NeedsInput()) and the output y;
  // dx may be dy itself.
  void Backward(const MatIn<S>& x, const MatIn<S>& y, const MatIn<S>& dy, MatOut<S> dx) const;

 private:
  config::Activation kind_;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_ACTIVATION_H_
