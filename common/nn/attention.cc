#include "common/nn/attention.h"

#include <cmath>

namespace rgmt::nn {

template <typename S>
MultiHeadAttention<S>::MultiHeadAttention(Index dim, int heads, bool causal, ParamLayout* layout,
                                          const std::string& name)
    : dim_(dim), heads_(heads), causal_(causal) {
  RGMT_CHECK(heads >= 1 && dim % heads == 0) << name << ": dim " << dim << ", heads " << heads;
  head_dim_ = dim / heads;
  q_ = Linear<S>(dim, dim, layout, name + ".q");
  kv_ = Linear<S>(dim, 2 * dim, layout, name + ".kv");
  out_ = Linear<S>(dim, dim, layout, name + ".out");
}

template <typename S>
void MultiHeadAttention<S>::Reserve(Index batch, Index tq, Index tk, Cache* cache) const {
  cache->q.Reserve(dim_ * tq * batch);
  cache->kv.Reserve(2 * dim_ * tk * batch);
  cache->probs.Reserve(tk * tq * heads_ * batch);
  cache->ctx.Reserve(dim_ * tq * batch);
  cache->dctx.Reserve(dim_ * tq * batch);
  cache->dq.Reserve(dim_ * tq * batch);
  cache->dkv.Reserve(2 * dim_ * tk * batch);
  cache->dprobs.Reserve(tk * tq);
}

template <typename S>
void MultiHeadAttention<S>::Init(VecOut<S> params, InitRng* rng) const {
  q_.Init(params, rng);
  kv_.Init(params, rng);
  out_.Init(params, rng);
}

template <typename S>
void MultiHeadAttention<S>::Forward(const VecIn<S>& params, const MatIn<S>& xq, const MatIn<S>& xkv,
                                    Index tq, Index tk, MatOut<S> out, Cache* cache) const {
  RGMT_CHECK(tq >= 1 && tk >= 1 && xq.cols() % tq == 0 && (!causal_ || tq <= tk))
      << "MultiHeadAttention: tq " << tq << ", tk " << tk << ", xq cols " << xq.cols();
  const Index batch = xq.cols() / tq;
  RGMT_CHECK(xkv.cols() == tk * batch && out.rows() == dim_ && out.cols() == xq.cols())
      << "MultiHeadAttention: batch " << batch << ", xkv cols " << xkv.cols() << " (tk " << tk
      << "), out " << out.rows() << "x" << out.cols();
  Reserve(batch, tq, tk, cache);
  cache->batch = batch;
  cache->tq = tq;
  cache->tk = tk;
  auto q = cache->q.View(dim_, tq * batch);
  auto kv = cache->kv.View(2 * dim_, tk * batch);
  auto probs = cache->probs.View(tk, tq * heads_ * batch);
  auto ctx = cache->ctx.View(dim_, tq * batch);
  q_.Forward(params, xq, q);
  kv_.Forward(params, xkv, kv);
  const S scale = S(1) / std::sqrt(static_cast<S>(head_dim_));
  const Index dh = head_dim_;
  for (Index b = 0; b < batch; ++b) {
    for (Index h = 0; h < heads_; ++h) {
      const auto qh = q.block(h * dh, b * tq, dh, tq);
      const auto kh = kv.block(h * dh, b * tk, dh, tk);
      const auto vh = kv.block(dim_ + h * dh, b * tk, dh, tk);
      auto p = probs.middleCols((b * heads_ + h) * tq, tq);
      p = (kh.transpose().lazyProduct(qh)) * scale;
      for (Index i = 0; i < tq; ++i) {
        const Index visible = causal_ ? tk - tq + i + 1 : tk;
        auto col = p.col(i).head(visible);
        col.array() = (col.array() - col.maxCoeff()).exp();
        col /= col.sum();
        p.col(i).tail(tk - visible).setZero();
      }
      ctx.block(h * dh, b * tq, dh, tq) = vh.lazyProduct(p);
    }
  }
  out_.Forward(params, ctx, out);
}

template <typename S>
void MultiHeadAttention<S>::Backward(const VecIn<S>& params, const MatIn<S>& xq,
                                     const MatIn<S>& xkv, const MatIn<S>& dout, Cache* cache,
                                     MatOut<S> dxq, MatOut<S> dxkv, VecOut<S> grads) const {
  const Index batch = cache->batch, tq = cache->tq, tk = cache->tk;
  RGMT_CHECK(dout.rows() == dim_ && dout.cols() == tq * batch && xq.cols() == tq * batch &&
             xkv.cols() == tk * batch)
      << "MultiHeadAttention::Backward: dout " << dout.rows() << "x" << dout.cols()
      << ", cached batch " << batch << " tq " << tq << " tk " << tk;
  const auto q = cache->q.View(dim_, tq * batch);
  const auto kv = cache->kv.View(2 * dim_, tk * batch);
  const auto probs = cache->probs.View(tk, tq * heads_ * batch);
  const auto ctx = cache->ctx.View(dim_, tq * batch);
  auto dctx = cache->dctx.View(dim_, tq * batch);
  auto dq = cache->dq.View(dim_, tq * batch);
  auto dkv = cache->dkv.View(2 * dim_, tk * batch);
  auto ds = cache->dprobs.View(tk, tq);
  out_.Backward(params, ctx, dout, dctx, grads);
  const S scale = S(1) / std::sqrt(static_cast<S>(head_dim_));
  const Index dh = head_dim_;
  for (Index b = 0; b < batch; ++b) {
    for (Index h = 0; h < heads_; ++h) {
      const auto qh = q.block(h * dh, b * tq, dh, tq);
      const auto kh = kv.block(h * dh, b * tk, dh, tk);
      const auto vh = kv.block(dim_ + h * dh, b * tk, dh, tk);
      const auto p = probs.middleCols((b * heads_ + h) * tq, tq);
      const auto dc = dctx.block(h * dh, b * tq, dh, tq);
      dkv.block(dim_ + h * dh, b * tk, dh, tk) = dc.lazyProduct(p.transpose());
      ds = vh.transpose().lazyProduct(dc);
      // Softmax backward per query column: ds = p * (dp - <p, dp>), times the score scale.
      for (Index i = 0; i < tq; ++i) {
        const S dot = p.col(i).dot(ds.col(i));
        ds.col(i).array() = p.col(i).array() * (ds.col(i).array() - dot) * scale;
      }
      dq.block(h * dh, b * tq, dh, tq) = kh.lazyProduct(ds);
      dkv.block(h * dh, b * tk, dh, tk) = qh.lazyProduct(ds.transpose());
    }
  }
  q_.Backward(params, xq, dq, dxq, grads);
  kv_.Backward(params, xkv, dkv, dxkv, grads);
}

template <typename S>
double MultiHeadAttention<S>::ForwardMacs(Index batch, Index tq, Index tk) const {
  const double d = static_cast<double>(dim_);
  return static_cast<double>(batch) * (d * d * (2.0 * tq + 2.0 * tk) + 2.0 * tq * tk * d);
}

template class MultiHeadAttention<float>;
template class MultiHeadAttention<double>;

}  // namespace rgmt::nn
