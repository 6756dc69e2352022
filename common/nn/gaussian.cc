#include "common/nn/gaussian.h"

#include <cmath>

namespace rgmt::nn {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)

template <typename S>
void CheckShapes(const char* what, const MatIn<S>& mean, const VecIn<S>& log_std,
                 const MatIn<S>& other) {
  RGMT_CHECK(log_std.size() == mean.rows() && other.rows() == mean.rows() &&
             other.cols() == mean.cols())
      << what << ": mean " << mean.rows() << "x" << mean.cols() << ", log_std " << log_std.size()
      << ", other " << other.rows() << "x" << other.cols();
}

}  // namespace

template <typename S>
void GaussianLogProb(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& actions,
                     VecOut<S> log_prob) {
  CheckShapes<S>("GaussianLogProb", mean, log_std, actions);
  RGMT_CHECK(log_prob.size() == mean.cols()) << "log_prob size " << log_prob.size();
  const VecX<S> inv_std = (-log_std.array()).exp();
  const S constant = -log_std.sum() - S(0.5 * kLog2Pi) * static_cast<S>(mean.rows());
  for (Index b = 0; b < mean.cols(); ++b) {
    log_prob(b) =
        S(-0.5) * ((actions.col(b) - mean.col(b)).cwiseProduct(inv_std)).squaredNorm() + constant;
  }
}

template <typename S>
void GaussianLogProbBackward(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& actions,
                             const VecIn<S>& dlog_prob, MatOut<S> dmean, VecOut<S> dlog_std) {
  CheckShapes<S>("GaussianLogProbBackward", mean, log_std, actions);
  RGMT_CHECK(dlog_prob.size() == mean.cols() && dmean.rows() == mean.rows() &&
             dmean.cols() == mean.cols() && dlog_std.size() == log_std.size())
      << "GaussianLogProbBackward: dlog_prob " << dlog_prob.size() << ", dmean " << dmean.rows()
      << "x" << dmean.cols();
  const VecX<S> inv_var = (S(-2) * log_std.array()).exp();
  for (Index b = 0; b < mean.cols(); ++b) {
    const S g = dlog_prob(b);
    dmean.col(b).array() += g * (actions.col(b) - mean.col(b)).array() * inv_var.array();
    dlog_std.array() +=
        g * ((actions.col(b) - mean.col(b)).array().square() * inv_var.array() - S(1));
  }
}

template <typename S>
double GaussianEntropy(const VecIn<S>& log_std) {
  return static_cast<double>(log_std.sum()) +
         0.5 * static_cast<double>(log_std.size()) * (1.0 + kLog2Pi);
}

template <typename S>
void GaussianKl(const MatIn<S>& old_mean, const VecIn<S>& old_log_std, const MatIn<S>& new_mean,
                const VecIn<S>& new_log_std, VecOut<S> kl) {
  CheckShapes<S>("GaussianKl", old_mean, old_log_std, new_mean);
  RGMT_CHECK(new_log_std.size() == old_log_std.size() && kl.size() == old_mean.cols())
      << "GaussianKl: new_log_std " << new_log_std.size() << ", kl " << kl.size();
  // KL = sum_j log(s_new / s_old) + (s_old^2 + (mu_old - mu_new)^2) / (2 s_new^2) - 1/2.
  const VecX<S> old_var = (S(2) * old_log_std.array()).exp();
  const VecX<S> inv_new_var = (S(-2) * new_log_std.array()).exp();
  const S base = (new_log_std - old_log_std).sum() +
                 S(0.5) * old_var.cwiseProduct(inv_new_var).sum() -
                 S(0.5) * static_cast<S>(old_log_std.size());
  for (Index b = 0; b < old_mean.cols(); ++b) {
    kl(b) =
        base +
        S(0.5) * ((old_mean.col(b) - new_mean.col(b)).array().square() * inv_new_var.array()).sum();
  }
}

template <typename S>
void GaussianSample(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& noise,
                    MatOut<S> actions) {
  CheckShapes<S>("GaussianSample", mean, log_std, noise);
  RGMT_CHECK(actions.rows() == mean.rows() && actions.cols() == mean.cols())
      << "GaussianSample: actions " << actions.rows() << "x" << actions.cols();
  const VecX<S> stddev = log_std.array().exp();
  for (Index b = 0; b < mean.cols(); ++b) {
    actions.col(b) = mean.col(b) + stddev.cwiseProduct(noise.col(b));
  }
}

#define RGMT_NN_INSTANTIATE(S)                                                                    \
  template void GaussianLogProb<S>(const MatIn<S>&, const VecIn<S>&, const MatIn<S>&, VecOut<S>); \
  template void GaussianLogProbBackward<S>(const MatIn<S>&, const VecIn<S>&, const MatIn<S>&,     \
                                           const VecIn<S>&, MatOut<S>, VecOut<S>);                \
  template double GaussianEntropy<S>(const VecIn<S>&);                                            \
  template void GaussianKl<S>(const MatIn<S>&, const VecIn<S>&, const MatIn<S>&, const VecIn<S>&, \
                              VecOut<S>);                                                         \
  template void GaussianSample<S>(const MatIn<S>&, const VecIn<S>&, const MatIn<S>&, MatOut<S>);
RGMT_NN_INSTANTIATE(float)
RGMT_NN_INSTANTIATE(double)
#undef RGMT_NN_INSTANTIATE

}  // namespace rgmt::nn
