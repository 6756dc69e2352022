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

template <typename S>
void LayerNorm<S>::Forward(const VecIn<S>& params, const MatIn<S>& x, MatOut<S> y,
                           Cache* cache) const {
  RGMT_CHECK(x.rows() == dim_ && y.rows() == dim_ && y.cols() == x.cols())
      << "LayerNorm " << dim_ << ": x " << x.rows() << "x" << x.cols() << ", y " << y.rows() << "x"
      << y.cols();
  const Index n = x.cols();
  cache->cols = n;
  auto xhat = cache->xhat.Get(dim_, n);
  auto rstd = cache->rstd.Get(1, n);
  const auto gamma = ParamVector<S>(params, gamma_offset_, dim_);
  const auto beta = ParamVector<S>(params, beta_offset_, dim_);
  const S inv_dim = S(1) / static_cast<S>(dim_);
  for (Index c = 0; c < n; ++c) {
    const S mean = x.col(c).sum() * inv_dim;
    xhat.col(c).array() = x.col(c).array() - mean;
    const S var = xhat.col(c).squaredNorm() * inv_dim;
    const S r = S(1) / std::sqrt(var + eps_);
    rstd(0, c) = r;
    xhat.col(c) *= r;
    y.col(c).array() = xhat.col(c).array() * gamma.array() + beta.array();
  }
}

template <typename S>
void LayerNorm<S>::Backward(const VecIn<S>& params, const MatIn<S>& dy, const Cache& cache,
                            MatOut<S> dx, VecOut<S> grads) const {
  const Index n = cache.cols;
  RGMT_CHECK(dy.rows() == dim_ && dy.cols() == n && dx.rows() == dim_ && dx.cols() == n)
      << "LayerNorm::Backward " << dim_ << "x" << n << ": dy " << dy.rows() << "x" << dy.cols()
      << ", dx " << dx.rows() << "x" << dx.cols();
  const auto xhat = cache.xhat.View(dim_, n);
  const auto rstd = cache.rstd.View(1, n);
  const auto gamma = ParamVector<S>(params, gamma_offset_, dim_);
  auto dgamma = ParamVector<S>(grads, gamma_offset_, dim_);
  auto dbeta = ParamVector<S>(grads, beta_offset_, dim_);
  const S inv_dim = S(1) / static_cast<S>(dim_);
  for (Index c = 0; c < n; ++c) {
    dgamma.array() += dy.col(c).array() * xhat.col(c).array();
    dbeta += dy.col(c);
    // dxhat = gamma * dy; dx = rstd * (dxhat - mean(dxhat) - xhat * mean(dxhat * xhat)).
    const S mean_g = dy.col(c).dot(gamma) * inv_dim;
    const S mean_gx = (dy.col(c).array() * gamma.array() * xhat.col(c).array()).sum() * inv_dim;
    dx.col(c).array() =
        rstd(0, c) * (dy.col(c).array() * gamma.array() - mean_g - xhat.col(c).array() * mean_gx);
  }
}

template class LayerNorm<float>;
template class LayerNorm<double>;

}  // namespace rgmt::nn
