// The asymmetric critic: an MLP [input_dim, critic_hidden_dims..., 1] (ELU by default) over
// the privileged observation the environment defines (input_dim x B) -> value (1 x B).
// Tensors "critic.<i>.weight" / "critic.<i>.bias"; PyTorch's default Linear initialisation.
// With empirical_normalization the input first passes the running normalisation
// "critic_input_norm" (input_norm.h), held in the same parameter vector.
#ifndef RGMT_COMMON_NN_CRITIC_H_
#define RGMT_COMMON_NN_CRITIC_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "common/nn/input_norm.h"
#include "common/nn/mlp.h"
#include "common/nn/parallel.h"
#include "common/nn/params.h"
#include "common/nn/types.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::nn {

template <typename S>
class CriticT {
 public:
  struct Cache {
    typename Mlp<S>::Cache mlp;
    Buffer<S> obs;  // a copy of the input, for the first layer's weight gradient
    Index batch = 0;
  };
  struct Workspace {
    std::vector<Cache> caches;
    std::vector<Buffer<S>> value, dvalue;
    std::vector<VecX<S>> slot_grads;
  };
  // Per-chunk loss of ForwardBackward: given the values of columns [begin, begin + count),
  // returns the chunk's loss and ADDS d loss / d value to dvalue (zeroed). Called
  // concurrently for different chunks.
  using LossFn = std::function<double(Index begin, const VecIn<S>& value, VecOut<S> dvalue)>;

  // `config` with defaults applied (critic_hidden_dims, activation); input_dim >= 1.
  CriticT(const config::PolicyConfig& config, Index input_dim, uint64_t seed);

  Index input_dim() const { return mlp_.in(); }
  const InputNorm<S>& input_norm() const { return norm_; }
  Index num_params() const { return layout_.size(); }
  const ParamLayout& layout() const { return layout_; }
  VecX<S>& params() { return params_; }
  const VecX<S>& params() const { return params_; }

  // value (1 x B) = critic(obs), keeping what Backward needs.
  void Forward(const MatIn<S>& obs, Cache* cache, MatOut<S> value) const;
  // Adds to grads the parameter gradient for d loss / d value = dvalue (1 x B).
  void Backward(const MatIn<S>& dvalue, Cache* cache, VecOut<S> grads) const;
  // Sizes `cache` and the calling thread's GEMM scratch for batches up to `batch`.
  void ReserveTraining(Index batch, Cache* cache) const;

  // value = critic(obs) over OpenMP threads.
  void ForwardParallel(const MatIn<S>& obs, MatOut<S> value, const ParallelOptions& options,
                       Workspace* workspace) const;
  // Forward, `loss`, Backward over chunks in parallel; adds the summed gradient to grads and
  // returns the summed loss; bitwise identical for any options.threads.
  double ForwardBackward(const MatIn<S>& obs, const LossFn& loss, VecOut<S> grads,
                         const ParallelOptions& options, Workspace* workspace) const;

  double ForwardMacsPerSample() const { return mlp_.ForwardMacs(1); }
  double TrainMacsPerSample() const;

 private:
  ParamLayout layout_;
  Mlp<S> mlp_;
  InputNorm<S> norm_;
  VecX<S> params_;
};

using Critic = CriticT<float>;

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_CRITIC_H_
