// The learner's loss terms, each returning its value and ADDING its gradient w.r.t. the
// network outputs (log_prob or mean / log_std, value). Per-sample terms are reduced as
// sum_i w_i l_i with caller-given weights: w_i = 1/B is the mean; a 0/1 mask over its count,
// a loss coefficient or a chunk of a larger batch (w_i = 1/B_total) fold into w.
#ifndef RGMT_COMMON_NN_LOSSES_H_
#define RGMT_COMMON_NN_LOSSES_H_

#include "common/nn/types.h"

namespace rgmt::nn {

// PPO's clipped surrogate (Schulman et al. 2017, rsl_rl), r_i = exp(logp_i - old_logp_i):
//   sum_i w_i max(-A_i r_i, -A_i clip(r_i, 1 - clip, 1 + clip)).
// Adds d/dlog_prob to dlog_prob.
template <typename S>
double PpoSurrogateLoss(const VecIn<S>& log_prob, const VecIn<S>& old_log_prob,
                        const VecIn<S>& advantages, const VecIn<S>& weights, double clip,
                        VecOut<S> dlog_prob);

// The same from the Gaussian (log_prob of `actions` under mean, log_std); adds d/dmean and
// d/dlog_std. Allocates two B-vectors.
template <typename S>
double PpoSurrogateLoss(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& actions,
                        const VecIn<S>& old_log_prob, const VecIn<S>& advantages,
                        const VecIn<S>& weights, double clip, MatOut<S> dmean, VecOut<S> dlog_std);

// Value loss against the returns R. clip > 0 (rsl_rl's clipped value loss):
//   sum_i w_i max((v_i - R_i)^2, (v_old_i + clip(v_i - v_old_i, -clip, clip) - R_i)^2);
// clip <= 0: sum_i w_i (v_i - R_i)^2. Adds d/dvalue.
template <typename S>
double ValueLoss(const VecIn<S>& value, const VecIn<S>& old_value, const VecIn<S>& returns,
                 const VecIn<S>& weights, double clip, VecOut<S> dvalue);

// scale * H(log_std), H the per-sample Gaussian entropy (the same for every sample, so
// scale = coefficient * sum of weights; negative for PPO's entropy bonus). Adds scale to
// every dlog_std entry.
template <typename S>
double EntropyLoss(const VecIn<S>& log_std, double scale, VecOut<S> dlog_std);

// PACE's consolidation term E ||a_theta(s) - a_ref(s)||^2 on the means:
//   sum_i w_i ||mean_i - ref_mean_i||^2. Adds d/dmean.
template <typename S>
double ConsolidationLoss(const MatIn<S>& mean, const MatIn<S>& ref_mean, const VecIn<S>& weights,
                         MatOut<S> dmean);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_LOSSES_H_
