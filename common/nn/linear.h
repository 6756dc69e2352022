// Affine layer y = W x + b, W: out x in, b: out (tensors "<name>.weight", "<name>.bias").
#ifndef RGMT_COMMON_NN_LINEAR_H_
#define RGMT_COMMON_NN_LINEAR_H_

#include <string>

#include "common/nn/params.h"
#include "common/nn/types.h"

namespace rgmt::nn {

template <typename S>
class Linear {
 public:
  Linear() = default;
  // Registers W and b in `layout`.
  Linear(Index in, Index out, ParamLayout* layout, const std::string& name);

  Index in() const { return in_; }
  Index out() const { return out_; }
  Index weight_offset() const { return w_offset_; }
  Index bias_offset() const { return b_offset_; }

  // PyTorch's nn.Linear default: W and b ~ U(-1/sqrt(in), 1/sqrt(in)).
  void Init(VecOut<S> params, InitRng* rng) const;
  // y = W x + b; x: in x B, y: out x B (y must not alias x).
  void Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y) const;
  // Adds dW = dy x^T and db = dy 1 to `grads`. If dx is not empty, sets it to the gradient
  // of rows [dx_row, dx_row + dx.rows()) of x: W[:, those columns]^T dy.
  void Backward(const VecIn<S>& params, const MatIn<S>& x, const MatIn<S>& dy, MatOut<S> dx,
                VecOut<S> grads, Index dx_row = 0) const;
  // Multiply-adds of Forward for a batch of `cols` columns.
  double ForwardMacs(Index cols) const { return static_cast<double>(in_) * out_ * cols; }

 private:
  Index in_ = 0;
  Index out_ = 0;
  Index w_offset_ = 0;
  Index b_offset_ = 0;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_LINEAR_H_
