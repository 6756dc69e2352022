// The actor's diagonal Gaussian: a ~ N(mean, diag(exp(log_std))^2), mean: A x B (one column
// per sample), log_std: A (a learned, state-independent vector). Backward functions ADD their
// gradients to the outputs, so several loss terms can share one gradient buffer.
#ifndef RGMT_COMMON_NN_GAUSSIAN_H_
#define RGMT_COMMON_NN_GAUSSIAN_H_

#include "common/nn/types.h"

namespace rgmt::nn {

// log_prob[b] = -0.5 sum_j ((a_jb - mean_jb) / sigma_j)^2 - sum_j log_std_j - 0.5 A log(2 pi).
template <typename S>
void GaussianLogProb(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& actions,
                     VecOut<S> log_prob);

// Adds the gradient of sum_b dlog_prob[b] * log_prob[b] w.r.t. mean and log_std:
// dmean += dlog_prob * (a - mean) / sigma^2, dlog_std += sum_b dlog_prob * (z^2 - 1).
template <typename S>
void GaussianLogProbBackward(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& actions,
                             const VecIn<S>& dlog_prob, MatOut<S> dmean, VecOut<S> dlog_std);

// Entropy of one sample's Gaussian: sum_j log_std_j + 0.5 A (1 + log(2 pi)); its gradient
// w.r.t. every log_std entry is 1.
template <typename S>
double GaussianEntropy(const VecIn<S>& log_std);

// kl[b] = KL(N_old || N_new) of column b (rsl_rl's adaptive learning-rate statistic).
template <typename S>
void GaussianKl(const MatIn<S>& old_mean, const VecIn<S>& old_log_std, const MatIn<S>& new_mean,
                const VecIn<S>& new_log_std, VecOut<S> kl);

// actions = mean + exp(log_std) * noise, noise ~ N(0, I) drawn by the caller.
template <typename S>
void GaussianSample(const MatIn<S>& mean, const VecIn<S>& log_std, const MatIn<S>& noise,
                    MatOut<S> actions);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_GAUSSIAN_H_
