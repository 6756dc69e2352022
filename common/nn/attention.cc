#include "common/nn/attention.h"

#include <algorithm>
#include <cmath>

namespace rgmt::nn {
namespace {

// sum_i a[i] b[i] in 8 interleaved partial sums added in a fixed order (vectorises without
// -ffast-math; the same bits on every call).
template <typename S>
S LaneDot(const S* a, const S* b, Index n) {
  constexpr Index kLanes = 8;
  S acc[kLanes] = {};
  Index i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (Index j = 0; j < kLanes; ++j) acc[j] += a[i + j] * b[i + j];
  }
  for (Index j = 0; i < n; ++i, ++j) acc[j] += a[i] * b[i];
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

// One query (tq = 1: the history encoder's last block, the cross-attention) of one head of
// one sample: its tk scores as dot products, softmax, the weighted values; for the
// single-query shapes, plain loops beat Eigen's tiny products. k and v are dh x tk blocks
// (column stride: the projection's rows); p gets the tk probabilities, ctx the dh outputs.
template <typename S, typename Block>
void AttendOneQuery(const S* q, const Block& k, const Block& v, S scale, S* p, S* ctx) {
  const Index dh = k.rows(), tk = k.cols();
  for (Index j = 0; j < tk; ++j) p[j] = LaneDot(q, k.data() + j * k.outerStride(), dh) * scale;
  auto pv = Eigen::Map<Eigen::Array<S, Eigen::Dynamic, 1>>(p, tk);
  pv = (pv - pv.maxCoeff()).exp();
  pv /= pv.sum();
  std::fill(ctx, ctx + dh, S(0));
  for (Index j = 0; j < tk; ++j) {
    const S* vj = v.data() + j * v.outerStride();
    for (Index t = 0; t < dh; ++t) ctx[t] += p[j] * vj[t];
  }
}

// AttendOneQuery's backward from dctx (dh): sets dq (dh) and the dh x tk blocks dk and dv; ds
// is scratch for tk values.
template <typename S, typename Block, typename OutBlock>
void BackwardOneQuery(const S* q, const Block& k, const Block& v, const S* p, const S* dctx,
                      S scale, S* ds, S* dq, OutBlock dk, OutBlock dv) {
  const Index dh = k.rows(), tk = k.cols();
  for (Index j = 0; j < tk; ++j) {
    ds[j] = LaneDot(v.data() + j * v.outerStride(), dctx, dh);
    S* dvj = dv.data() + j * dv.outerStride();
    for (Index t = 0; t < dh; ++t) dvj[t] = p[j] * dctx[t];
  }
  // Softmax backward: ds = p * (dp - <p, dp>), times the score scale.
  const S dot = LaneDot(p, ds, tk);
  for (Index j = 0; j < tk; ++j) ds[j] = p[j] * (ds[j] - dot) * scale;
  std::fill(dq, dq + dh, S(0));
  for (Index j = 0; j < tk; ++j) {
    const S* kj = k.data() + j * k.outerStride();
    S* dkj = dk.data() + j * dk.outerStride();
    for (Index t = 0; t < dh; ++t) {
      dq[t] += ds[j] * kj[t];
      dkj[t] = ds[j] * q[t];
    }
  }
}

}  // namespace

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
      auto ch = ctx.block(h * dh, b * tq, dh, tq);
      if (tq == 1) {
        AttendOneQuery<S>(qh.data(), kh, vh, scale, p.data(), ch.data());
        continue;
      }
      p = (kh.transpose().lazyProduct(qh)) * scale;
      for (Index i = 0; i < tq; ++i) {
        const Index visible = causal_ ? tk - tq + i + 1 : tk;
        auto col = p.col(i).head(visible);
        col.array() = (col.array() - col.maxCoeff()).exp();
        col /= col.sum();
        p.col(i).tail(tk - visible).setZero();
      }
      ch = vh.lazyProduct(p);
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
  out_.Backward(params, ctx, dout, dctx, grads);
  const S scale = S(1) / std::sqrt(static_cast<S>(head_dim_));
  const Index dh = head_dim_;
  auto ds = cache->dprobs.View(tk, tq);
  for (Index b = 0; b < batch; ++b) {
    for (Index h = 0; h < heads_; ++h) {
      const auto qh = q.block(h * dh, b * tq, dh, tq);
      const auto kh = kv.block(h * dh, b * tk, dh, tk);
      const auto vh = kv.block(dim_ + h * dh, b * tk, dh, tk);
      const auto p = probs.middleCols((b * heads_ + h) * tq, tq);
      const auto dc = dctx.block(h * dh, b * tq, dh, tq);
      auto dqh = dq.block(h * dh, b * tq, dh, tq);
      auto dkh = dkv.block(h * dh, b * tk, dh, tk);
      auto dvh = dkv.block(dim_ + h * dh, b * tk, dh, tk);
      if (tq == 1) {
        BackwardOneQuery<S>(qh.data(), kh, vh, p.data(), dc.data(), scale, ds.data(), dqh.data(),
                            dkh, dvh);
        continue;
      }
      dvh = dc.lazyProduct(p.transpose());
      ds = vh.transpose().lazyProduct(dc);
      // Softmax backward per query column: ds = p * (dp - <p, dp>), times the score scale.
      for (Index i = 0; i < tq; ++i) {
        const S dot = p.col(i).dot(ds.col(i));
        ds.col(i).array() = p.col(i).array() * (ds.col(i).array() - dot) * scale;
      }
      dqh = kh.lazyProduct(ds);
      dkh = qh.lazyProduct(ds.transpose());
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
