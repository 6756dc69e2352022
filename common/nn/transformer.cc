#include "common/nn/transformer.h"

namespace rgmt::nn {

template <typename S>
TransformerBlock<S>::TransformerBlock(Index dim, int heads, Index ff_dim,
                                      config::Activation activation, bool last_only,
                                      ParamLayout* layout, const std::string& name)
    : dim_(dim), last_only_(last_only) {
  ln1_ = LayerNorm<S>(dim, layout, name + ".ln1");
  attn_ = MultiHeadAttention<S>(dim, heads, /*causal=*/true, layout, name + ".attn");
  ln2_ = LayerNorm<S>(dim, layout, name + ".ln2");
  ff_ = Mlp<S>({static_cast<int>(dim), static_cast<int>(ff_dim), static_cast<int>(dim)}, activation,
               layout, name + ".ff");
}

template <typename S>
void TransformerBlock<S>::Init(VecOut<S> params, InitRng* rng) const {
  ln1_.Init(params);
  attn_.Init(params, rng);
  ln2_.Init(params);
  ff_.Init(params, rng);
}

template <typename S>
void TransformerBlock<S>::Forward(const VecIn<S>& params, const MatIn<S>& x, Index tokens,
                                  MatOut<S> y, Cache* cache) const {
  const Index n = x.cols();
  RGMT_CHECK(tokens >= 1 && n % tokens == 0 && x.rows() == dim_)
      << "TransformerBlock: x " << x.rows() << "x" << n << ", tokens " << tokens;
  const Index batch = n / tokens;
  const Index nq = last_only_ ? batch : n;
  RGMT_CHECK(y.rows() == dim_ && y.cols() == nq)
      << "TransformerBlock: y " << y.rows() << "x" << y.cols() << ", want " << dim_ << "x" << nq;
  cache->batch = batch;
  cache->tokens = tokens;
  auto a = cache->a.Get(dim_, n);
  auto att = cache->att.Get(dim_, nq);
  auto x1 = cache->x1.Get(dim_, nq);
  auto c = cache->c.Get(dim_, nq);
  ln1_.Forward(params, x, a, &cache->ln1);
  if (last_only_) {
    auto aq = cache->aq.Get(dim_, batch);
    for (Index b = 0; b < batch; ++b) aq.col(b) = a.col(b * tokens + tokens - 1);
    attn_.Forward(params, aq, a, 1, tokens, att, &cache->attn);
    for (Index b = 0; b < batch; ++b) x1.col(b) = x.col(b * tokens + tokens - 1) + att.col(b);
  } else {
    attn_.Forward(params, a, a, tokens, tokens, att, &cache->attn);
    x1 = x + att;
  }
  ln2_.Forward(params, x1, c, &cache->ln2);
  ff_.Forward(params, c, y, &cache->ff);
  y += x1;
}

template <typename S>
void TransformerBlock<S>::Backward(const VecIn<S>& params, const MatIn<S>& x, const MatIn<S>& dy,
                                   Cache* cache, MatOut<S> dx, VecOut<S> grads) const {
  const Index batch = cache->batch, tokens = cache->tokens;
  const Index n = batch * tokens;
  const Index nq = last_only_ ? batch : n;
  RGMT_CHECK(x.cols() == n && dy.rows() == dim_ && dy.cols() == nq && dx.rows() == dim_ &&
             dx.cols() == n)
      << "TransformerBlock::Backward: x cols " << x.cols() << ", dy " << dy.rows() << "x"
      << dy.cols() << ", dx " << dx.rows() << "x" << dx.cols() << ", cached " << n;
  const auto a = cache->a.View(dim_, n);
  const auto c = cache->c.View(dim_, nq);
  auto dc = cache->att.View(dim_, nq);  // the attention output is not needed any more
  auto dx1 = cache->dx1.Get(dim_, nq);
  auto da = cache->da.Get(dim_, n);
  ff_.Backward(params, c, dy, &cache->ff, dc, grads);
  ln2_.Backward(params, dc, cache->ln2, dc, grads);
  dx1 = dy + dc;
  if (last_only_) {
    auto daq = cache->daq.Get(dim_, batch);
    attn_.Backward(params, cache->aq.View(dim_, batch), a, dx1, &cache->attn, daq, da, grads);
    for (Index b = 0; b < batch; ++b) da.col(b * tokens + tokens - 1) += daq.col(b);
  } else {
    auto daq = cache->daq.Get(dim_, n);
    attn_.Backward(params, a, a, dx1, &cache->attn, daq, da, grads);
    da += daq;
  }
  ln1_.Backward(params, da, cache->ln1, dx, grads);
  if (last_only_) {
    for (Index b = 0; b < batch; ++b) dx.col(b * tokens + tokens - 1) += dx1.col(b);
  } else {
    dx += dx1;
  }
}

template <typename S>
double TransformerBlock<S>::ForwardMacs(Index batch, Index tokens) const {
  const Index tq = last_only_ ? 1 : tokens;
  return attn_.ForwardMacs(batch, tq, tokens) + ff_.ForwardMacs(tq * batch);
}

template <typename S>
HistoryEncoder<S>::HistoryEncoder(Index dim, Index tokens, int layers, int heads, Index ff_dim,
                                  config::Activation activation, ParamLayout* layout,
                                  const std::string& name)
    : dim_(dim), tokens_(tokens) {
  RGMT_CHECK(layers >= 1) << name << ": layers " << layers;
  pos_ = PositionalEmbedding<S>(dim, tokens, layout, name + ".pos");
  for (int l = 0; l < layers; ++l) {
    blocks_.emplace_back(dim, heads, ff_dim, activation, /*last_only=*/l == layers - 1, layout,
                         name + "." + std::to_string(l));
  }
  ln_f_ = LayerNorm<S>(dim, layout, name + ".ln_f");
}

template <typename S>
void HistoryEncoder<S>::Init(VecOut<S> params, InitRng* rng) const {
  pos_.Init(params, rng);
  for (const TransformerBlock<S>& b : blocks_) b.Init(params, rng);
  ln_f_.Init(params);
}

template <typename S>
void HistoryEncoder<S>::Forward(const VecIn<S>& params, const MatIn<S>& tokens, MatOut<S> h,
                                Cache* cache) const {
  const Index n = tokens.cols();
  RGMT_CHECK(tokens.rows() == dim_ && n % tokens_ == 0 && h.rows() == dim_ &&
             h.cols() == n / tokens_)
      << "HistoryEncoder: tokens " << tokens.rows() << "x" << n << " (T " << tokens_ << "), h "
      << h.rows() << "x" << h.cols();
  const Index batch = n / tokens_;
  const size_t layers = blocks_.size();
  cache->batch = batch;
  cache->out.resize(layers);
  cache->blocks.resize(layers);
  auto e = cache->e.Get(dim_, n);
  pos_.Forward(params, tokens, e);
  for (size_t l = 0; l < layers; ++l) {
    auto out = cache->out[l].Get(dim_, blocks_[l].last_only() ? batch : n);
    const auto in = l == 0 ? e : cache->out[l - 1].View(dim_, n);
    blocks_[l].Forward(params, in, tokens_, out, &cache->blocks[l]);
  }
  ln_f_.Forward(params, cache->out[layers - 1].View(dim_, batch), h, &cache->ln_f);
}

template <typename S>
void HistoryEncoder<S>::Backward(const VecIn<S>& params, const MatIn<S>& dh, Cache* cache,
                                 MatOut<S> dtokens, VecOut<S> grads) const {
  const Index batch = cache->batch;
  const Index n = batch * tokens_;
  RGMT_CHECK(dh.rows() == dim_ && dh.cols() == batch && dtokens.rows() == dim_ &&
             dtokens.cols() == n)
      << "HistoryEncoder::Backward: dh " << dh.rows() << "x" << dh.cols() << ", dtokens "
      << dtokens.rows() << "x" << dtokens.cols() << ", cached batch " << batch;
  const Index layers = static_cast<Index>(blocks_.size());
  auto dlast = cache->dlast.Get(dim_, batch);
  ln_f_.Backward(params, dh, cache->ln_f, dlast, grads);
  // Block l writes its input gradient into buffer l % 2 (dtokens for block 0).
  auto buffer = [cache](Index l) -> Buffer<S>& { return (l % 2) ? cache->grad_a : cache->grad_b; };
  for (Index l = layers - 1; l >= 0; --l) {
    const auto in = l == 0 ? cache->e.View(dim_, n) : cache->out[l - 1].View(dim_, n);
    const auto dy = l == layers - 1 ? cache->dlast.View(dim_, batch) : buffer(l + 1).View(dim_, n);
    if (l == 0) {
      blocks_[l].Backward(params, in, dy, &cache->blocks[l], dtokens, grads);
    } else {
      blocks_[l].Backward(params, in, dy, &cache->blocks[l], buffer(l).Get(dim_, n), grads);
    }
  }
  pos_.Backward(dtokens, grads);
}

template <typename S>
double HistoryEncoder<S>::ForwardMacs(Index batch) const {
  double macs = 0;
  for (const TransformerBlock<S>& b : blocks_) macs += b.ForwardMacs(batch, tokens_);
  return macs;
}

template class TransformerBlock<float>;
template class TransformerBlock<double>;
template class HistoryEncoder<float>;
template class HistoryEncoder<double>;

}  // namespace rgmt::nn
