#include "common/nn/layer_norm.h"

#include <cmath>

namespace rgmt::nn {

template <typename S>
LayerNorm<S>::LayerNorm(Index dim, ParamLayout* layout, const std::string& name, double eps)
    : dim_(dim), eps_(static_cast<S>(eps)) {
  RGMT_CHECK(dim >= 1) << name << ": dim " << dim;
  gamma_offset_ = layout->Add(name + ".weight", dim, 1);
  beta_offset_ = layout->Add(name + ".bias", dim, 1);
}

template <typename S>
void LayerNorm<S>::Init(VecOut<S> params) const {
  ParamVector<S>(params, gamma_offset_, dim_).setOnes();
  ParamVector<S>(params, beta_offset_, dim_).setZero();
}

namespace {

// Sums of n values in kLanes interleaved partial sums added in a fixed order: they vectorise
// without -ffast-math, and give the same bits on every call.
constexpr Index kLanes = 8;

template <typename S, typename F>
S LaneSum(Index n, F term) {
  S acc[kLanes] = {};
  Index i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (Index j = 0; j < kLanes; ++j) acc[j] += term(i + j);
  }
  for (Index j = 0; i < n; ++i, ++j) acc[j] += term(i);
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

}  // namespace

template <typename S>
void LayerNorm<S>::Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y,
                           Cache* cache) const {
  RGMT_CHECK(x.rows() == dim_ && y.rows() == dim_ && y.cols() == x.cols())
      << "LayerNorm " << dim_ << ": x " << x.rows() << "x" << x.cols() << ", y " << y.rows() << "x"
      << y.cols();
  const Index n = x.cols(), d = dim_;
  cache->cols = n;
  auto xhat = cache->xhat.Get(d, n);
  auto rstd = cache->rstd.Get(1, n);
  const S* gamma = params.data() + gamma_offset_;
  const S* beta = params.data() + beta_offset_;
  const S inv_dim = S(1) / static_cast<S>(d);
  for (Index c = 0; c < n; ++c) {
    const S* xc = x.data() + c * x.outerStride();
    S* hc = xhat.data() + c * d;
    S* yc = y.data() + c * y.outerStride();
    const S mean = LaneSum<S>(d, [xc](Index i) { return xc[i]; }) * inv_dim;
    for (Index i = 0; i < d; ++i) hc[i] = xc[i] - mean;
    const S var = LaneSum<S>(d, [hc](Index i) { return hc[i] * hc[i]; }) * inv_dim;
    const S r = S(1) / std::sqrt(var + eps_);
    rstd(0, c) = r;
    for (Index i = 0; i < d; ++i) {
      hc[i] *= r;
      yc[i] = hc[i] * gamma[i] + beta[i];
    }
  }
}

template <typename S>
void LayerNorm<S>::Backward(const VecIn<S>& params, const MatIn<S>& dy, const Cache& cache,
                            MatOut<S> dx, VecOut<S> grads) const {
  const Index n = cache.cols, d = dim_;
  RGMT_CHECK(dy.rows() == d && dy.cols() == n && dx.rows() == d && dx.cols() == n)
      << "LayerNorm::Backward " << d << "x" << n << ": dy " << dy.rows() << "x" << dy.cols()
      << ", dx " << dx.rows() << "x" << dx.cols();
  const auto xhat = cache.xhat.View(d, n);
  const auto rstd = cache.rstd.View(1, n);
  const S* gamma = params.data() + gamma_offset_;
  S* dgamma = grads.data() + gamma_offset_;
  S* dbeta = grads.data() + beta_offset_;
  const S inv_dim = S(1) / static_cast<S>(d);
  for (Index c = 0; c < n; ++c) {
    const S* gc = dy.data() + c * dy.outerStride();  // dx may be dy: read before written
    const S* hc = xhat.data() + c * d;
    S* dc = dx.data() + c * dx.outerStride();
    for (Index i = 0; i < d; ++i) {
      dgamma[i] += gc[i] * hc[i];
      dbeta[i] += gc[i];
    }
    // dxhat = gamma * dy; dx = rstd * (dxhat - mean(dxhat) - xhat * mean(dxhat * xhat)).
    const S mean_g = LaneSum<S>(d, [gc, gamma](Index i) { return gc[i] * gamma[i]; }) * inv_dim;
    const S mean_gx =
        LaneSum<S>(d, [gc, gamma, hc](Index i) { return gc[i] * gamma[i] * hc[i]; }) * inv_dim;
    const S r = rstd(0, c);
    for (Index i = 0; i < d; ++i) dc[i] = r * (gc[i] * gamma[i] - mean_g - hc[i] * mean_gx);
  }
}

template class LayerNorm<float>;
template class LayerNorm<double>;

}  // namespace rgmt::nn
