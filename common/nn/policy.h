// The actor of Sec. "Policy Architecture":
//
//   z^o_k = LN_o(f_o(o_k)), z^a_k = LN_a(f_a(a_k))                  k = 0..H-1 (oldest first)
//   H_t = [z^a_0, z^o_0, z^a_1, z^o_1, ..., z^a_{H-1}, z^o_{H-1}]     2H tokens, last = z^o_t
//   h_t = Enc_hist(H_t)            causal pre-LN transformer + learned positional embedding
//   e_tau = LN_g(f_g(g_tau)) + p_tau                                  the 2L+1 command tokens
//   u_t = CrossAttn(Q = W_q h_t, K = V = [e])                         one query
//   u_hat = FSQ(u_t)               2 tokens x 32 dims, L levels, straight-through gradient
//   mean = MLP_actor([N(o_t, a_{t-1}), u_hat]) (29), log_std a learned vector; N is the
//          running input normalisation (input_norm.h; identity when switched off)
//
// Choices the paper leaves open (documented defaults, all in the config): the history encoder
// is history_layers (2) pre-LN blocks with history_heads (4) heads and a history_ff_dim (128)
// ELU feed-forward, then a final LayerNorm; h_t is the last token's output. Encoder MLPs have
// the activation between layers, not after the last (LN follows). The cross-attention has
// cross_attention_heads (4) heads and query/key/value/output projections, no residual.
// Ablations: unified_encoder encodes each frame [o_k; a_k] with one MLP (the state encoder's
// hidden/output sizes) and one LayerNorm into H tokens; use_fsq = false feeds u_t directly.
//
// Initialisation (seeded, deterministic on every platform): every Linear as PyTorch's
// default (U(-1/sqrt(in), 1/sqrt(in)) for weight and bias), LayerNorm 1 / 0, positional
// embeddings N(0, 0.02^2), the actor's last layer scaled by actor_output_init_scale,
// log_std = log(init_noise_std), the input normalisation at identity.
//
// Input: obs, PolicyIo::obs_dim() x B, one flat sample per column (layout in PolicyIo).
//
// Threads: const methods may run concurrently on distinct caches / workspaces; products run
// single-threaded (gemm.h), so a result never depends on how many threads exist.
// ForwardParallel / ForwardBackward split the batch over OpenMP threads and are bitwise
// identical for any thread count (parallel.h). ForwardInference uses the policy's own
// workspace: one thread per Policy. Copyable: a copy (e.g. PACE's frozen pi_ref) owns its
// parameters and workspace.
#ifndef RGMT_COMMON_NN_POLICY_H_
#define RGMT_COMMON_NN_POLICY_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "common/nn/attention.h"
#include "common/nn/fsq.h"
#include "common/nn/input_norm.h"
#include "common/nn/layer_norm.h"
#include "common/nn/mlp.h"
#include "common/nn/parallel.h"
#include "common/nn/params.h"
#include "common/nn/policy_config.h"
#include "common/nn/positional_embedding.h"
#include "common/nn/transformer.h"
#include "common/nn/types.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::nn {

template <typename S>
class PolicyT {
 public:
  // Everything Forward keeps for Backward, and Backward's scratch; reusable, grows to the
  // largest batch seen. One per thread.
  struct Cache {
    Index batch = 0;
    Buffer<S> o_tok, a_tok, zo, za, tokens, h, g_tok, zg, u, actor_in, du;
    Buffer<S> dh, dzg, dtokens, dzo, dza;
    typename Mlp<S>::Cache fo, fa, fg, actor;
    typename LayerNorm<S>::Cache ln_o, ln_a, ln_g;
    typename HistoryEncoder<S>::Cache hist;
    typename MultiHeadAttention<S>::Cache cross;
    typename Fsq<S>::Cache fsq;
  };

  // Per-thread caches and per-slot gradients of the parallel paths; reusable.
  struct Workspace {
    std::vector<Cache> caches;
    std::vector<Buffer<S>> mean, dmean;
    std::vector<VecX<S>> dlog_std;
    std::vector<VecX<S>> slot_grads;
  };

  // Per-chunk loss of ForwardBackward: given the chunk's columns [begin, begin + count) of
  // the batch (mean: A x count) and log_std, returns the chunk's loss and ADDS its gradients
  // to dmean (A x count, zeroed) and dlog_std (zeroed). Called concurrently for different
  // chunks.
  using LossFn = std::function<double(Index begin, const MatIn<S>& mean, const VecIn<S>& log_std,
                                      MatOut<S> dmean, VecOut<S> dlog_std)>;

  // Builds and initialises the actor. `config` must have defaults applied and pass
  // ValidatePolicyConfig(config, io) (CHECK-fails otherwise; use Create for a Status).
  PolicyT(const config::PolicyConfig& config, const PolicyIo& io, uint64_t seed)
      : PolicyT(config, io, seed, /*allocate=*/true) {}
  // Applies the defaults, validates, builds.
  static StatusOr<std::unique_ptr<PolicyT>> Create(config::PolicyConfig config, const PolicyIo& io,
                                                   uint64_t seed);
  // The parameter count Create would give, from the layout alone (nothing of that size is
  // allocated): a reader checks a file's sizes against it before building the network.
  static StatusOr<Index> NumParamsOf(config::PolicyConfig config, const PolicyIo& io);

  const config::PolicyConfig& config() const { return config_; }
  const PolicyIo& io() const { return io_; }
  Index obs_dim() const { return io_.obs_dim(); }
  Index action_dim() const { return io_.action_dim; }
  Index num_params() const { return layout_.size(); }
  const ParamLayout& layout() const { return layout_; }
  // The flat parameter vector (Adam updates it in place; a weights file stores it).
  VecX<S>& params() { return params_; }
  const VecX<S>& params() const { return params_; }
  Eigen::Map<const VecX<S>> log_std() const;
  // The running normalisation of the actor MLP's [o_t, a_{t-1}] (dim 0 when
  // empirical_normalization is off).
  const InputNorm<S>& input_norm() const { return norm_; }
  // For gradient checks only: FSQ without rounding (see Fsq).
  void set_fsq_rounding(bool round) { fsq_.set_round(round); }

  // Training path: mean = actor(obs), keeping what Backward needs in `cache`.
  void Forward(const MatIn<S>& obs, Cache* cache, MatOut<S> mean) const;
  // Adds to `grads` (num_params) the gradient of a loss whose gradients w.r.t. the outputs
  // of the last Forward on `cache` are dmean (A x B) and dlog_std (A).
  void Backward(const MatIn<S>& dmean, const VecIn<S>& dlog_std, Cache* cache,
                VecOut<S> grads) const;

  // Batches run through the inference path in chunks of this many columns (the activations
  // of a chunk stay in cache).
  static constexpr Index kInferenceChunk = 128;
  // Makes the inference path allocation-free on the calling thread: sizes the workspace for
  // min(max_batch, kInferenceChunk) columns and this thread's GEMM scratch.
  void ReserveInference(Index max_batch = kInferenceChunk);
  // mean = actor(obs) through the preallocated workspace, kInferenceChunk columns at a time;
  // allocates nothing on a thread that called ReserveInference (for batches larger than its
  // max_batch too, when that was >= kInferenceChunk). Not thread-safe (one Policy per thread).
  void ForwardInference(const MatIn<S>& obs, MatOut<S> mean);
  // Sizes `cache` and the calling thread's GEMM scratch so that Forward and Backward of up
  // to `batch` samples allocate nothing.
  void ReserveTraining(Index batch, Cache* cache) const;

  // mean = actor(obs) for a large batch over OpenMP threads (columns are independent).
  void ForwardParallel(const MatIn<S>& obs, MatOut<S> mean, const ParallelOptions& options,
                       Workspace* workspace) const;
  // Forward, `loss` and Backward over the batch's chunks in parallel; adds the summed
  // gradient to grads and returns the summed loss. Bitwise identical for any
  // options.threads (see parallel.h).
  double ForwardBackward(const MatIn<S>& obs, const LossFn& loss, VecOut<S> grads,
                         const ParallelOptions& options, Workspace* workspace) const;

  // Multiply-adds of one Forward and of one Forward + Backward, per sample.
  double ForwardMacsPerSample() const;
  double TrainMacsPerSample() const;

 private:
  void Init(uint64_t seed);
  void EncodeHistory(const MatIn<S>& obs, Cache* cache) const;
  void BackwardHistory(Cache* cache, VecOut<S> grads) const;

  config::PolicyConfig config_;
  PolicyIo io_;
  Index dim_ = 0;     // token size
  Index tokens_ = 0;  // history tokens: 2H, or H with the unified encoder
  bool unified_ = false;
  bool use_fsq_ = true;
  // `allocate` false: the layout only (NumParamsOf).
  PolicyT(const config::PolicyConfig& config, const PolicyIo& io, uint64_t seed, bool allocate);

  ParamLayout layout_;
  Mlp<S> fo_, fa_, fg_, actor_;
  LayerNorm<S> ln_o_, ln_a_, ln_g_;
  HistoryEncoder<S> hist_;
  PositionalEmbedding<S> pos_g_;
  MultiHeadAttention<S> cross_;
  Fsq<S> fsq_;
  InputNorm<S> norm_;
  Index log_std_offset_ = 0;
  VecX<S> params_;
  Cache inference_;
};

using Policy = PolicyT<float>;

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_POLICY_H_
