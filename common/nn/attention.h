// Multi-head scaled dot-product attention (Vaswani et al. 2017) with input projections:
//   Q = Wq xq + bq, [K; V] = Wkv xkv + bkv, head h: softmax(K_h^T Q_h / sqrt(dh)) weights V_h,
//   out = Wo concat_h(...) + bo, dh = dim / heads.
// Sequences are dim x (T*B) (tokens of a sample contiguous). Used as
//  - the causal self-attention of the history encoder: query i of a sample sits at position
//    tk - tq + i and sees keys 0..that position (tq = tk for full blocks, tq = 1 for the
//    last block, where only the last token's output is used), and
//  - the cross-attention from h_t (tq = 1) to the command tokens (tk = 2L + 1).
// Tensors "<name>.q.*" (dim x dim), "<name>.kv.*" (2dim x dim), "<name>.out.*" (dim x dim).
#ifndef RGMT_COMMON_NN_ATTENTION_H_
#define RGMT_COMMON_NN_ATTENTION_H_

#include <string>

#include "common/nn/linear.h"
#include "common/nn/params.h"
#include "common/nn/types.h"

namespace rgmt::nn {

template <typename S>
class MultiHeadAttention {
 public:
  // What Forward keeps for Backward (and Backward's scratch); reusable across calls.
  struct Cache {
    Buffer<S> q;      // dim x (tq*B) projected queries
    Buffer<S> kv;     // 2dim x (tk*B): keys (rows [0, dim)), values (rows [dim, 2dim))
    Buffer<S> probs;  // tk x (tq*heads*B), column (b*heads + h)*tq + i
    Buffer<S> ctx;    // dim x (tq*B) concatenated head outputs
    Buffer<S> dctx, dq, dkv, dprobs;
    Index batch = 0;
    Index tq = 0;
    Index tk = 0;
  };

  MultiHeadAttention() = default;
  // CHECK-fails unless heads divides dim.
  MultiHeadAttention(Index dim, int heads, bool causal, ParamLayout* layout,
                     const std::string& name);

  Index dim() const { return dim_; }
  int heads() const { return heads_; }
  bool causal() const { return causal_; }
  // Makes room in `cache` for `batch` samples of tq queries and tk keys.
  void Reserve(Index batch, Index tq, Index tk, Cache* cache) const;

  void Init(VecOut<S> params, InitRng* rng) const;
  // xq: dim x (tq*B), xkv: dim x (tk*B), out: dim x (tq*B); causal needs tq <= tk.
  void Forward(const VecIn<S>& params, const MatIn<S>& xq, const MatIn<S>& xkv, Index tq, Index tk,
               MatOut<S> out, Cache* cache) const;
  // Adds the parameter gradients to grads; sets dxq and dxkv (either may be empty to skip).
  void Backward(const VecIn<S>& params, const MatIn<S>& xq, const MatIn<S>& xkv,
                const MatIn<S>& dout, Cache* cache, MatOut<S> dxq, MatOut<S> dxkv,
                VecOut<S> grads) const;
  // Multiply-adds of Forward (projections and the two attention products).
  double ForwardMacs(Index batch, Index tq, Index tk) const;

 private:
  Index dim_ = 0;
  int heads_ = 1;
  Index head_dim_ = 0;
  bool causal_ = false;
  Linear<S> q_, kv_, out_;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_ATTENTION_H_
