#include "common/nn/input_norm.h"

#include <algorithm>
#include <cmath>

#include "common/util/status.h"

namespace rgmt::nn {

template <typename S>
InputNorm<S>::InputNorm(Index dim, ParamLayout* layout, const std::string& name) : dim_(dim) {
  RGMT_CHECK(dim >= 1) << name << ": dim " << dim;
  mean_offset_ = layout->Add(name + ".mean", dim, 1);
  inv_std_offset_ = layout->Add(name + ".inv_std", dim, 1);
}

template <typename S>
void InputNorm<S>::Init(VecOut<S> params) const {
  ParamVector<S>(params, mean_offset_, dim_).setZero();
  ParamVector<S>(params, inv_std_offset_, dim_).setOnes();
}

template <typename S>
void InputNorm<S>::Apply(const VecIn<S>& params, MatOut<S> x) const {
  RGMT_CHECK(x.rows() >= dim_) << "InputNorm: " << x.rows() << " rows, want >= " << dim_;
  const auto mean = ParamVector<S>(params, mean_offset_, dim_);
  const auto inv = ParamVector<S>(params, inv_std_offset_, dim_);
  const S clip = static_cast<S>(kNormClip);
  for (Index c = 0; c < x.cols(); ++c) {
    S* col = x.col(c).data();
    for (Index r = 0; r < dim_; ++r) col[r] = std::clamp((col[r] - mean[r]) * inv[r], -clip, clip);
  }
}

template <typename S>
void InputNorm<S>::Set(const Eigen::VectorXd& mean, const Eigen::VectorXd& var,
                       VecOut<S> params) const {
  RGMT_CHECK(mean.size() == dim_ && var.size() == dim_)
      << "InputNorm::Set: sizes " << mean.size() << ", " << var.size();
  auto m = ParamVector<S>(params, mean_offset_, dim_);
  auto inv = ParamVector<S>(params, inv_std_offset_, dim_);
  for (Index r = 0; r < dim_; ++r) {
    m[r] = static_cast<S>(mean[r]);
    inv[r] = static_cast<S>(1.0 / (std::sqrt(std::max(0.0, var[r])) + kNormStdEps));
  }
}

template <typename S>
Eigen::Map<const VecX<S>> InputNorm<S>::mean(const VecIn<S>& params) const {
  return Eigen::Map<const VecX<S>>(params.data() + mean_offset_, dim_);
}

template <typename S>
Eigen::Map<const VecX<S>> InputNorm<S>::inv_std(const VecIn<S>& params) const {
  return Eigen::Map<const VecX<S>>(params.data() + inv_std_offset_, dim_);
}

template class InputNorm<float>;
template class InputNorm<double>;

RunningMoments::RunningMoments(Index dim)
    : mean_(Eigen::VectorXf::Zero(dim)), m2_(Eigen::VectorXf::Zero(dim)) {}

Eigen::VectorXd RunningMoments::variance() const {
  if (count_ <= 0) return Eigen::VectorXd::Zero(dim());
  return m2_.cast<double>() / count_;
}

void RunningMoments::Add(const Eigen::Ref<const Eigen::MatrixXf>& x) {
  RGMT_CHECK(x.rows() == dim()) << "RunningMoments::Add: " << x.rows() << " rows, want " << dim();
  const double n = static_cast<double>(x.cols());
  if (n == 0) return;
  const Eigen::MatrixXd b = x.cast<double>();
  const Eigen::VectorXd bmean = b.rowwise().mean();
  const Eigen::VectorXd bm2 = (b.colwise() - bmean).rowwise().squaredNorm();
  const double total = count_ + n;
  const Eigen::VectorXd delta = bmean - mean_.cast<double>();
  mean_ = (mean_.cast<double>() + delta * (n / total)).cast<float>();
  m2_ = (m2_.cast<double>() + bm2 + delta.cwiseProduct(delta) * (count_ * n / total)).cast<float>();
  count_ = total;
}

Eigen::VectorXf RunningMoments::State() const {
  Eigen::VectorXf s(2 * dim());
  s << mean_, m2_;
  return s;
}

Status RunningMoments::Restore(double count, const Eigen::VectorXf& state) {
  if (state.size() != 2 * dim()) {
    return InvalidArgumentError("input statistics have " + std::to_string(state.size()) +
                                " values, expected " + std::to_string(2 * dim()));
  }
  if (!(count >= 0))
    return InvalidArgumentError("input statistics count " + std::to_string(count) + " is negative");
  count_ = count;
  mean_ = state.head(dim());
  m2_ = state.tail(dim());
  return OkStatus();
}

}  // namespace rgmt::nn
