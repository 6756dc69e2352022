// Finite scalar quantization (Mentzer et al. 2023) of the command feature u_t: every entry is
// bounded to the L-level range, rounded, and rescaled to [-1, 1]:
//   half_l = (L - 1)(1 + 1e-3) / 2, offset = 0.5 if L is even else 0, shift = atanh(offset / half_l)
//   bound(z) = tanh(z + shift) * half_l - offset
//   y = round(bound(z)) / floor(L / 2)   (round half to even: torch.round / jnp.round of the
//                                         reference code, and ONNX's Round)
// with the straight-through gradient dy/dz = bound'(z) / floor(L / 2). The paper splits the
// 64-d u_t into 2 tokens of 32 dims; with one level count for every dimension the split does
// not change the computation (a token's code is its 32 levels), so the layer is elementwise.
// No parameters.
#ifndef RGMT_COMMON_NN_FSQ_H_
#define RGMT_COMMON_NN_FSQ_H_

#include "common/nn/types.h"

namespace rgmt::nn {

template <typename S>
class Fsq {
 public:
  struct Cache {
    Buffer<S> slope;  // bound'(z) / floor(L / 2), for the straight-through backward
    Index rows = 0;
    Index cols = 0;
  };

  Fsq() = default;
  // levels >= 2. `round` false drops the rounding: y = bound(z) / floor(L / 2), the smooth
  // function whose gradient the straight-through estimator returns (for gradient checks).
  explicit Fsq(int levels, bool round = true);

  int levels() const { return levels_; }
  bool round() const { return round_; }
  void set_round(bool round) { round_ = round; }
  // y = FSQ(z); y may be z itself.
  void Forward(const MatIn<S>& z, MatOut<S> y, Cache* cache) const;
  // dz = dy * bound'(z) / floor(L / 2); dz may be dy itself.
  void Backward(const MatIn<S>& dy, const Cache& cache, MatOut<S> dz) const;

 private:
  int levels_ = 2;
  bool round_ = true;
  S half_l_ = 0;
  S offset_ = 0;
  S shift_ = 0;
  S inv_half_width_ = 1;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_FSQ_H_
