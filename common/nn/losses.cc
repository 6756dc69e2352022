#include "common/nn/losses.h"

#include <algorithm>
#include <cmath>

#include "common/nn/gaussian.h"

namespace rgmt::nn {

template <typename S>
double PpoSurrogateLoss(const VecIn<S>& log_prob, const VecIn<S>& old_log_prob,
                        const VecIn<S>& advantages, const VecIn<S>& weights, double clip,
                        VecOut<S> dlog_prob) {
  const Index n = log_prob.size();
  RGMT_CHECK(old_log_prob.size() == n && advantages.size() == n && weights.size() == n &&
             dlog_prob.size() == n && clip > 0)
      << "PpoSurrogateLoss: sizes " << n << ", " << old_log_prob.size() << ", " << advantages.size()
      << ", " << weights.size() << ", " << dlog_prob.size() << "; clip " << clip;
  double loss = 0;
  for (Index i = 0; i < n; ++i) {
    const double ratio = std::exp(static_cast<double>(log_prob(i)) - old_log_prob(i));
    const double adv = advantages(i);
    const double clipped = std::clamp(ratio, 1.0 - clip, 1.0 + clip);
    const double unclipped_term = -adv * ratio;
    const double clipped_term = -adv * clipped;
    loss += weights(i) * std::max(unclipped_term, clipped_term);
    // The max takes the unclipped term (ties included): d(-A r)/dlogp = -A r. Otherwise the
    // clipped ratio is constant.
    if (unclipped_term >= clipped_term) dlog_prob(i) += static_cast<S>(weights(i) * unclipped_term);
  }
  return loss;
}

template <typename S>
double PpoSurrogateLoss(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& actions,
                        const VecIn<S>& old_log_prob, const VecIn<S>& advantages,
                        const VecIn<S>& weights, double clip, MatOut<S> dmean, VecOut<S> dlog_std) {
  VecX<S> log_prob(mean.cols());
  GaussianLogProb<S>(mean, log_std, actions, log_prob);
  VecX<S> dlog_prob = VecX<S>::Zero(mean.cols());
  const double loss =
      PpoSurrogateLoss<S>(log_prob, old_log_prob, advantages, weights, clip, dlog_prob);
  GaussianLogProbBackward<S>(mean, log_std, actions, dlog_prob, dmean, dlog_std);
  return loss;
}

template <typename S>
double ValueLoss(const VecIn<S>& value, const VecIn<S>& old_value, const VecIn<S>& returns,
                 const VecIn<S>& weights, double clip, VecOut<S> dvalue) {
  const Index n = value.size();
  RGMT_CHECK(old_value.size() == n && returns.size() == n && weights.size() == n &&
             dvalue.size() == n)
      << "ValueLoss: sizes " << n << ", " << old_value.size() << ", " << returns.size() << ", "
      << weights.size() << ", " << dvalue.size();
  double loss = 0;
  for (Index i = 0; i < n; ++i) {
    const double v = value(i);
    const double err = v - returns(i);
    if (clip <= 0) {
      loss += weights(i) * err * err;
      dvalue(i) += static_cast<S>(2.0 * weights(i) * err);
      continue;
    }
    const double delta = v - old_value(i);
    const double clipped_err = old_value(i) + std::clamp(delta, -clip, clip) - returns(i);
    if (err * err >= clipped_err * clipped_err) {
      loss += weights(i) * err * err;
      dvalue(i) += static_cast<S>(2.0 * weights(i) * err);
    } else {
      loss += weights(i) * clipped_err * clipped_err;
      // The clipped value moves with v only inside the clip range.
      if (std::abs(delta) < clip) dvalue(i) += static_cast<S>(2.0 * weights(i) * clipped_err);
    }
  }
  return loss;
}

template <typename S>
double EntropyLoss(const VecIn<S>& log_std, double scale, VecOut<S> dlog_std) {
  RGMT_CHECK(dlog_std.size() == log_std.size())
      << "EntropyLoss: log_std " << log_std.size() << ", dlog_std " << dlog_std.size();
  dlog_std.array() += static_cast<S>(scale);
  return scale * GaussianEntropy<S>(log_std);
}

template <typename S>
double ConsolidationLoss(const MatIn<S>& mean, const MatIn<S>& ref_mean, const VecIn<S>& weights,
                         MatOut<S> dmean) {
  RGMT_CHECK(ref_mean.rows() == mean.rows() && ref_mean.cols() == mean.cols() &&
             weights.size() == mean.cols() && dmean.rows() == mean.rows() &&
             dmean.cols() == mean.cols())
      << "ConsolidationLoss: mean " << mean.rows() << "x" << mean.cols() << ", ref "
      << ref_mean.rows() << "x" << ref_mean.cols() << ", weights " << weights.size();
  double loss = 0;
  for (Index i = 0; i < mean.cols(); ++i) {
    loss += weights(i) * static_cast<double>((mean.col(i) - ref_mean.col(i)).squaredNorm());
    dmean.col(i) += (S(2) * weights(i)) * (mean.col(i) - ref_mean.col(i));
  }
  return loss;
}

#define RGMT_NN_INSTANTIATE(S)                                                                     \
  template double PpoSurrogateLoss<S>(const VecIn<S>&, const VecIn<S>&, const VecIn<S>&,           \
                                      const VecIn<S>&, double, VecOut<S>);                         \
  template double PpoSurrogateLoss<S>(const MatIn<S>&, const VecIn<S>&, const MatIn<S>&,           \
                                      const VecIn<S>&, const VecIn<S>&, const VecIn<S>&, double,   \
                                      MatOut<S>, VecOut<S>);                                       \
  template double ValueLoss<S>(const VecIn<S>&, const VecIn<S>&, const VecIn<S>&, const VecIn<S>&, \
                               double, VecOut<S>);                                                 \
  template double EntropyLoss<S>(const VecIn<S>&, double, VecOut<S>);                              \
  template double ConsolidationLoss<S>(const MatIn<S>&, const MatIn<S>&, const VecIn<S>&,          \
                                       MatOut<S>);
RGMT_NN_INSTANTIATE(float)
RGMT_NN_INSTANTIATE(double)
#undef RGMT_NN_INSTANTIATE

}  // namespace rgmt::nn
