// Learned positional embedding over a sequence of `tokens` tokens: y[:, b*T + t] =
// x[:, b*T + t] + P[:, t]. Tensor "<name>" (dim x tokens), init N(0, 0.02^2) (GPT-2, ViT).
#ifndef RGMT_COMMON_NN_POSITIONAL_EMBEDDING_H_
#define RGMT_COMMON_NN_POSITIONAL_EMBEDDING_H_

#include <string>

#include "common/nn/params.h"
#include "common/nn/types.h"

namespace rgmt::nn {

template <typename S>
class PositionalEmbedding {
 public:
  PositionalEmbedding() = default;
  PositionalEmbedding(Index dim, Index tokens, ParamLayout* layout, const std::string& name);

  Index dim() const { return dim_; }
  Index tokens() const { return tokens_; }
  void Init(VecOut<S> params, InitRng* rng) const;
  // x, y: dim x (tokens * B); y may be x itself.
  void Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y) const;
  // Adds dP[:, t] = sum_b dy[:, b*T + t] to grads (dx = dy, nothing to compute).
  void Backward(const MatIn<S>& dy, VecOut<S> grads) const;

 private:
  Index dim_ = 0;
  Index tokens_ = 0;
  Index offset_ = 0;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_POSITIONAL_EMBEDDING_H_
