// Empirical input normalisation (rsl_rl's EmpiricalNormalization, BeyondMimic's
// empirical_normalization=True) for the inputs no LayerNorm sees: the actor MLP's direct
// [o_t, a_{t-1}] and the critic's whole privileged observation.
//
//   x_hat = clamp((x - mean) / (std + kStdEps), -kClip, kClip)
//
// The statistics live in the network's own parameter vector (tensors "<name>.mean" and
// "<name>.inv_std"), so they travel with the weights to the actors, are saved in every
// checkpoint and are frozen in evaluation and deployment. Nothing trains them: their
// gradient is always zero (Adam leaves them alone); the learner sets them from
// RunningMoments after each update. A fresh network holds mean 0 and inv_std 1 (identity).
#ifndef RGMT_COMMON_NN_INPUT_NORM_H_
#define RGMT_COMMON_NN_INPUT_NORM_H_

#include <Eigen/Core>

#include <cstdint>
#include <string>

#include "common/nn/params.h"
#include "common/nn/types.h"
#include "common/util/status.h"

namespace rgmt::nn {

inline constexpr double kNormStdEps = 1e-2;  // rsl_rl's eps: constant features stay finite
inline constexpr double kNormClip = 10.0;    // out-of-distribution inputs cannot explode

template <typename S>
class InputNorm {
 public:
  InputNorm() = default;
  InputNorm(Index dim, ParamLayout* layout, const std::string& name);

  Index dim() const { return dim_; }
  // Identity: mean 0, inv_std 1.
  void Init(VecOut<S> params) const;
  // In place on the first dim() rows of x.
  void Apply(const VecIn<S>& params, MatOut<S> x) const;
  // Writes mean and 1 / (sqrt(var) + kNormStdEps).
  void Set(const Eigen::VectorXd& mean, const Eigen::VectorXd& var, VecOut<S> params) const;
  Eigen::Map<const VecX<S>> mean(const VecIn<S>& params) const;
  Eigen::Map<const VecX<S>> inv_std(const VecIn<S>& params) const;

 private:
  Index dim_ = 0;
  Index mean_offset_ = 0;
  Index inv_std_offset_ = 0;
};

// Running mean and variance over every column ever added (Chan et al.'s parallel merge,
// computed in double precision): the learner's side of InputNorm. The state is rounded to
// float after each Add, so that State() / Restore() through a checkpoint resume bit for bit.
class RunningMoments {
 public:
  RunningMoments() = default;
  explicit RunningMoments(Index dim);

  Index dim() const { return mean_.size(); }
  double count() const { return count_; }
  Eigen::VectorXd mean() const { return mean_.cast<double>(); }
  // Population variance (0 before any sample).
  Eigen::VectorXd variance() const;
  // Adds the columns of x (dim() rows).
  void Add(const Eigen::Ref<const Eigen::MatrixXf>& x);
  // [mean; sum of squared deviations], 2 dim() floats, for a checkpoint.
  Eigen::VectorXf State() const;
  // Restores count and State(); kInvalidArgument on a size mismatch or a negative count.
  Status Restore(double count, const Eigen::VectorXf& state);

 private:
  double count_ = 0;
  Eigen::VectorXf mean_, m2_;
};

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_INPUT_NORM_H_
