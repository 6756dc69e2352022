// LayerNorm over the features of each column (Ba et al. 2016; torch.nn.LayerNorm):
// y = gamma * (x - mean) / sqrt(var + eps) + beta, biased variance, eps 1e-5.
// Tensors "<name>.weight" (gamma, init 1) and "<name>.bias" (beta, init 0).
#ifndef RGMT_COMMON_NN_LAYER_NORM_H_
#define RGMT_COMMON_NN_LAYER_NORM_H_

#include <string>

#include "common/nn/params.h"
#include "common/nn/types.h"

namespace rgmt::nn {

inline constexpr double kLayerNormEps = 1e-5;

template <typename S>
class LayerNorm {
 public:
  // What Forward keeps for Backward; reusable across calls (grows, never shrinks).
  struct Cache {
    Buffer<S> xhat;  // dim x B normalised input
    Buffer<S> rstd;  // 1 x B, 1 / sqrt(var + eps)
    Index cols = 0;
  };

  LayerNorm() = default;
  LayerNorm(Index dim, ParamLayout* layout, const std::string& name, double eps = kLayerNormEps);

  Index dim() const { return dim_; }
  void Init(VecOut<S> params) const;
  // y = LN(x); y may be x itself.
  void Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y, Cache* cache) const;
  // Adds dgamma, dbeta to grads; sets dx (dx may be dy itself).
  void Backward(const VecIn<S>& params, const MatIn<S>& dy, const Cache& cache, MatOut<S> dx,
                VecOut<S> grads) const;

 private:
  Index dim_ = 0;
  S eps_ = S(kLayerNormEps);
  Index gamma_offset_ = 0;
  Index beta_offset_ = 0;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_LAYER_NORM_H_
