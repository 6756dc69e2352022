// The causal history encoder: a pre-LN transformer (GPT-2 style) over the T interleaved
// state/action tokens.
//   e = tokens + P (learned positional embedding, dim x T)
//   block:  x1 = x + MHA_causal(LN1(x)),  y = x1 + FF(LN2(x1)),  FF = [dim, ff_dim, dim] MLP
//   h_t = LN_f(last token of the last block)
// The last block computes only the last token's output (its other outputs are unused), so
// its attention has one query that sees the whole sequence.
// Tensors "<name>.pos", "<name>.<l>.{ln1,attn,ln2,ff}.*", "<name>.ln_f.*".
#ifndef RGMT_COMMON_NN_TRANSFORMER_H_
#define RGMT_COMMON_NN_TRANSFORMER_H_

#include <string>
#include <vector>

#include "common/nn/attention.h"
#include "common/nn/layer_norm.h"
#include "common/nn/mlp.h"
#include "common/nn/params.h"
#include "common/nn/positional_embedding.h"
#include "common/nn/types.h"

namespace rgmt::nn {

// One pre-LN block; `last_only` blocks output only the last token of each sample.
template <typename S>
class TransformerBlock {
 public:
  struct Cache {
    typename LayerNorm<S>::Cache ln1, ln2;
    typename MultiHeadAttention<S>::Cache attn;
    typename Mlp<S>::Cache ff;
    Buffer<S> a;    // LN1(x), dim x (T*B)
    Buffer<S> aq;   // the queries' rows of a (last_only: dim x B)
    Buffer<S> x1;   // dim x (Tq*B)
    Buffer<S> c;    // LN2(x1)
    Buffer<S> att;  // attention output; backward scratch
    Buffer<S> da, daq, dx1;
    Index batch = 0;
    Index tokens = 0;
  };

  TransformerBlock() = default;
  TransformerBlock(Index dim, int heads, Index ff_dim, config::Activation activation,
                   bool last_only, ParamLayout* layout, const std::string& name);

  bool last_only() const { return last_only_; }
  void Init(VecOut<S> params, InitRng* rng) const;
  // x: dim x (T*B); y: dim x (T*B), or dim x B when last_only.
  void Forward(const VecIn<S>& params, const MatIn<S>& x, Index tokens, MatOut<S> y,
               Cache* cache) const;
  // Adds the parameter gradients; sets dx (dim x (T*B)).
  void Backward(const VecIn<S>& params, const MatIn<S>& x, const MatIn<S>& dy, Cache* cache,
                MatOut<S> dx, VecOut<S> grads) const;
  double ForwardMacs(Index batch, Index tokens) const;

 private:
  Index dim_ = 0;
  bool last_only_ = false;
  LayerNorm<S> ln1_, ln2_;
  MultiHeadAttention<S> attn_;
  Mlp<S> ff_;
};

template <typename S>
class HistoryEncoder {
 public:
  struct Cache {
    Buffer<S> e;                 // tokens + positional embedding
    std::vector<Buffer<S>> out;  // output of block l (the last: dim x B)
    std::vector<typename TransformerBlock<S>::Cache> blocks;
    typename LayerNorm<S>::Cache ln_f;
    Buffer<S> grad_a, grad_b, dlast;
    Index batch = 0;
  };

  HistoryEncoder() = default;
  // `tokens` is the sequence length T; layers >= 1; heads divides dim.
  HistoryEncoder(Index dim, Index tokens, int layers, int heads, Index ff_dim,
                 config::Activation activation, ParamLayout* layout, const std::string& name);

  Index dim() const { return dim_; }
  Index tokens() const { return tokens_; }
  void Init(VecOut<S> params, InitRng* rng) const;
  // tokens: dim x (T*B) -> h: dim x B.
  void Forward(const VecIn<S>& params, const MatIn<S>& tokens, MatOut<S> h, Cache* cache) const;
  // Adds the parameter gradients; sets dtokens (dim x (T*B)).
  void Backward(const VecIn<S>& params, const MatIn<S>& dh, Cache* cache, MatOut<S> dtokens,
                VecOut<S> grads) const;
  double ForwardMacs(Index batch) const;

 private:
  Index dim_ = 0;
  Index tokens_ = 0;
  PositionalEmbedding<S> pos_;
  std::vector<TransformerBlock<S>> blocks_;
  LayerNorm<S> ln_f_;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_TRANSFORMER_H_
