// Multi-layer perceptron: Linear layers dims[0] -> dims[1] -> ... -> dims.back() with the
// activation after every layer but the last (rsl_rl's actor/critic and the paper's input
// encoders f_o, f_a, f_g). Tensors "<name>.<i>.weight" / "<name>.<i>.bias".
#ifndef RGMT_COMMON_NN_MLP_H_
#define RGMT_COMMON_NN_MLP_H_

#include <string>
#include <vector>

#include "common/nn/activation.h"
#include "common/nn/linear.h"
#include "common/nn/params.h"
#include "common/nn/types.h"

namespace rgmt::nn {

template <typename S>
class Mlp {
 public:
  // What Forward keeps for Backward; reusable across calls.
  struct Cache {
    std::vector<Buffer<S>> pre;   // pre-activations of hidden layer i (GELU only)
    std::vector<Buffer<S>> post;  // outputs of hidden layer i
    Buffer<S> grad_a, grad_b;     // backward scratch
    Index cols = 0;
  };

  Mlp() = default;
  // dims: input, hidden..., output (at least 2 entries, all >= 1).
  Mlp(const std::vector<int>& dims, config::Activation activation, ParamLayout* layout,
      const std::string& name);

  Index in() const { return layers_.front().in(); }
  Index out() const { return layers_.back().out(); }
  const std::vector<Linear<S>>& layers() const { return layers_; }
  // Makes room in `cache` for batches of up to `cols` columns.
  void Reserve(Index cols, Cache* cache) const;

  void Init(VecOut<S> params, InitRng* rng) const;
  // y = MLP(x); x: in x B, y: out x B.
  void Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y, Cache* cache) const;
  // Adds the parameter gradients to grads. If dx is not empty, sets it to the gradient of
  // rows [dx_row, dx_row + dx.rows()) of x.
  void Backward(const VecIn<S>& params, const MatIn<S>& x, const MatIn<S>& dy, Cache* cache,
                MatOut<S> dx, VecOut<S> grads, Index dx_row = 0) const;
  // Multiply-adds of Forward for `cols` columns.
  double ForwardMacs(Index cols) const;

 private:
  std::vector<Linear<S>> layers_;
  Activation<S> activation_;
  Index max_width_ = 0;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_MLP_H_
