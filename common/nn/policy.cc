#include "common/nn/policy.h"

#include <algorithm>
#include <cmath>

#include "common/nn/gemm.h"
#include "common/nn/slot_parallel.h"

namespace rgmt::nn {
namespace {

std::vector<int> Dims(const google::protobuf::RepeatedField<int32_t>& field) {
  return std::vector<int>(field.begin(), field.end());
}

// The largest row or column count of any 2-d tensor: bounds every GEMM's m and k.
Index MaxWidth(const ParamLayout& layout) {
  Index width = 1;
  for (const TensorSpec& t : layout.tensors()) width = std::max({width, t.rows, t.cols});
  return width;
}

}  // namespace

template <typename S>
PolicyT<S>::PolicyT(const config::PolicyConfig& config, const PolicyIo& io, uint64_t seed,
                    bool allocate)
    : config_(config), io_(io) {
  const Status status = ValidatePolicyConfig(config, io);
  RGMT_CHECK(status.ok()) << status.ToString();
  unified_ = config.unified_encoder();
  use_fsq_ = config.use_fsq();
  const config::Activation act = config.activation();
  const int h = io.history_length;
  std::vector<int> state = Dims(config.state_encoder_dims());
  dim_ = state.back();
  if (unified_) {
    state[0] = io.prop_dim + io.action_dim;
    fo_ = Mlp<S>(state, act, &layout_, "unified_encoder");
    ln_o_ = LayerNorm<S>(dim_, &layout_, "unified_norm");
    tokens_ = h;
  } else {
    fo_ = Mlp<S>(state, act, &layout_, "state_encoder");
    ln_o_ = LayerNorm<S>(dim_, &layout_, "state_norm");
    fa_ = Mlp<S>(Dims(config.action_encoder_dims()), act, &layout_, "action_encoder");
    ln_a_ = LayerNorm<S>(dim_, &layout_, "action_norm");
    tokens_ = 2 * h;
  }
  hist_ = HistoryEncoder<S>(dim_, tokens_, config.history_layers(), config.history_heads(),
                            config.history_ff_dim(), act, &layout_, "history");
  fg_ = Mlp<S>(Dims(config.command_encoder_dims()), act, &layout_, "command_encoder");
  ln_g_ = LayerNorm<S>(dim_, &layout_, "command_norm");
  pos_g_ = PositionalEmbedding<S>(dim_, io.ref_tokens, &layout_, "command_pos");
  cross_ = MultiHeadAttention<S>(dim_, config.cross_attention_heads(), /*causal=*/false, &layout_,
                                 "cross");
  fsq_ = Fsq<S>(config.fsq_levels());
  std::vector<int> actor = {io.prop_dim + io.action_dim + static_cast<int>(dim_)};
  for (int d : config.actor_hidden_dims()) actor.push_back(d);
  actor.push_back(io.action_dim);
  actor_ = Mlp<S>(actor, act, &layout_, "actor");
  log_std_offset_ = layout_.Add("log_std", io.action_dim, 1);
  if (config.empirical_normalization())
    norm_ = InputNorm<S>(io.prop_dim + io.action_dim, &layout_, "actor_input_norm");
  if (allocate) Init(seed);
}

template <typename S>
StatusOr<Index> PolicyT<S>::NumParamsOf(config::PolicyConfig config, const PolicyIo& io) {
  ApplyPolicyDefaults(&config);
  RGMT_RETURN_IF_ERROR(ValidatePolicyConfig(config, io));
  return PolicyT<S>(config, io, /*seed=*/0, /*allocate=*/false).num_params();
}

template <typename S>
StatusOr<std::unique_ptr<PolicyT<S>>> PolicyT<S>::Create(config::PolicyConfig config,
                                                         const PolicyIo& io, uint64_t seed) {
  ApplyPolicyDefaults(&config);
  RGMT_RETURN_IF_ERROR(ValidatePolicyConfig(config, io));
  return std::make_unique<PolicyT<S>>(config, io, seed);
}

template <typename S>
void PolicyT<S>::Init(uint64_t seed) {
  params_ = VecX<S>::Zero(layout_.size());
  InitRng rng(seed);
  fo_.Init(params_, &rng);
  ln_o_.Init(params_);
  if (!unified_) {
    fa_.Init(params_, &rng);
    ln_a_.Init(params_);
  }
  hist_.Init(params_, &rng);
  fg_.Init(params_, &rng);
  ln_g_.Init(params_);
  pos_g_.Init(params_, &rng);
  cross_.Init(params_, &rng);
  actor_.Init(params_, &rng);
  const Linear<S>& last = actor_.layers().back();
  params_.segment(last.weight_offset(), last.in() * last.out()) *=
      static_cast<S>(config_.actor_output_init_scale());
  params_.segment(last.bias_offset(), last.out()) *=
      static_cast<S>(config_.actor_output_init_scale());
  if (norm_.dim() > 0) norm_.Init(params_);
  params_.segment(log_std_offset_, io_.action_dim)
      .setConstant(static_cast<S>(std::log(config_.init_noise_std())));
}

template <typename S>
Eigen::Map<const VecX<S>> PolicyT<S>::log_std() const {
  return Eigen::Map<const VecX<S>>(params_.data() + log_std_offset_, io_.action_dim);
}

template <typename S>
void PolicyT<S>::EncodeHistory(const MatIn<S>& obs, Cache* c) const {
  const Index n = obs.cols();
  const Index h = io_.history_length, p = io_.prop_dim, a = io_.action_dim;
  auto zo = c->zo.Get(dim_, h * n);
  if (unified_) {
    auto tok = c->o_tok.Get(p + a, h * n);
    for (Index b = 0; b < n; ++b) {
      for (Index k = 0; k < h; ++k) {
        tok.col(b * h + k).head(p) = obs.col(b).segment(io_.o_hist_offset() + k * p, p);
        tok.col(b * h + k).tail(a) = obs.col(b).segment(io_.a_hist_offset() + k * a, a);
      }
    }
    fo_.Forward(params_, tok, zo, &c->fo);
    ln_o_.Forward(params_, zo, zo, &c->ln_o);
    hist_.Forward(params_, zo, c->h.Get(dim_, n), &c->hist);
    return;
  }
  auto o_tok = c->o_tok.Get(p, h * n);
  auto a_tok = c->a_tok.Get(a, h * n);
  for (Index b = 0; b < n; ++b) {
    MatMap<S>(o_tok.data() + b * h * p, h * p, 1) = obs.col(b).segment(io_.o_hist_offset(), h * p);
    MatMap<S>(a_tok.data() + b * h * a, h * a, 1) = obs.col(b).segment(io_.a_hist_offset(), h * a);
  }
  auto za = c->za.Get(dim_, h * n);
  fo_.Forward(params_, o_tok, zo, &c->fo);
  ln_o_.Forward(params_, zo, zo, &c->ln_o);
  fa_.Forward(params_, a_tok, za, &c->fa);
  ln_a_.Forward(params_, za, za, &c->ln_a);
  // [z^a_0, z^o_0, z^a_1, z^o_1, ...]: the action before each observation comes first.
  auto tokens = c->tokens.Get(dim_, tokens_ * n);
  for (Index b = 0; b < n; ++b) {
    for (Index k = 0; k < h; ++k) {
      tokens.col(b * tokens_ + 2 * k) = za.col(b * h + k);
      tokens.col(b * tokens_ + 2 * k + 1) = zo.col(b * h + k);
    }
  }
  hist_.Forward(params_, tokens, c->h.Get(dim_, n), &c->hist);
}

template <typename S>
void PolicyT<S>::Forward(const MatIn<S>& obs, Cache* c, MatOut<S> mean) const {
  const Index n = obs.cols();
  RGMT_CHECK(obs.rows() == obs_dim() && mean.rows() == action_dim() && mean.cols() == n)
      << "Policy::Forward: obs " << obs.rows() << "x" << n << " (want " << obs_dim()
      << " rows), mean " << mean.rows() << "x" << mean.cols();
  const Index p = io_.prop_dim, a = io_.action_dim;
  const Index r = io_.ref_tokens, g = io_.ref_dim;
  c->batch = n;
  EncodeHistory(obs, c);
  auto g_tok = c->g_tok.Get(g, r * n);
  for (Index b = 0; b < n; ++b) {
    MatMap<S>(g_tok.data() + b * r * g, r * g, 1) = obs.col(b).segment(io_.ref_offset(), r * g);
  }
  auto zg = c->zg.Get(dim_, r * n);
  fg_.Forward(params_, g_tok, zg, &c->fg);
  ln_g_.Forward(params_, zg, zg, &c->ln_g);
  pos_g_.Forward(params_, zg, zg);
  auto u = c->u.Get(dim_, n);
  cross_.Forward(params_, c->h.View(dim_, n), zg, 1, r, u, &c->cross);
  auto actor_in = c->actor_in.Get(p + a + dim_, n);
  for (Index b = 0; b < n; ++b) {
    actor_in.col(b).head(p) = obs.col(b).segment(io_.o_t_offset(), p);
    actor_in.col(b).segment(p, a) = obs.col(b).segment(io_.a_prev_offset(), a);
  }
  if (norm_.dim() > 0) norm_.Apply(params_, actor_in);
  if (use_fsq_) {
    fsq_.Forward(u, actor_in.bottomRows(dim_), &c->fsq);
  } else {
    actor_in.bottomRows(dim_) = u;
  }
  actor_.Forward(params_, actor_in, mean, &c->actor);
}

template <typename S>
void PolicyT<S>::BackwardHistory(Cache* c, VecOut<S> grads) const {
  const Index n = c->batch;
  const Index h = io_.history_length, p = io_.prop_dim, a = io_.action_dim;
  auto dtokens = c->dtokens.Get(dim_, tokens_ * n);
  hist_.Backward(params_, c->dh.View(dim_, n), &c->hist, dtokens, grads);
  if (unified_) {
    ln_o_.Backward(params_, dtokens, c->ln_o, dtokens, grads);
    fo_.Backward(params_, c->o_tok.View(p + a, h * n), dtokens, &c->fo, NoGrad<S>(), grads);
    return;
  }
  auto dzo = c->dzo.Get(dim_, h * n);
  auto dza = c->dza.Get(dim_, h * n);
  for (Index b = 0; b < n; ++b) {
    for (Index k = 0; k < h; ++k) {
      dza.col(b * h + k) = dtokens.col(b * tokens_ + 2 * k);
      dzo.col(b * h + k) = dtokens.col(b * tokens_ + 2 * k + 1);
    }
  }
  ln_o_.Backward(params_, dzo, c->ln_o, dzo, grads);
  fo_.Backward(params_, c->o_tok.View(p, h * n), dzo, &c->fo, NoGrad<S>(), grads);
  ln_a_.Backward(params_, dza, c->ln_a, dza, grads);
  fa_.Backward(params_, c->a_tok.View(a, h * n), dza, &c->fa, NoGrad<S>(), grads);
}

template <typename S>
void PolicyT<S>::Backward(const MatIn<S>& dmean, const VecIn<S>& dlog_std, Cache* c,
                          VecOut<S> grads) const {
  const Index n = c->batch;
  const Index p = io_.prop_dim, a = io_.action_dim;
  const Index r = io_.ref_tokens, g = io_.ref_dim;
  RGMT_CHECK(dmean.rows() == a && dmean.cols() == n && dlog_std.size() == a &&
             grads.size() == num_params())
      << "Policy::Backward: dmean " << dmean.rows() << "x" << dmean.cols() << " (batch " << n
      << "), dlog_std " << dlog_std.size() << ", grads " << grads.size() << " (want "
      << num_params() << ")";
  ParamVector<S>(grads, log_std_offset_, a) += dlog_std;
  auto du = c->du.Get(dim_, n);
  actor_.Backward(params_, c->actor_in.View(p + a + dim_, n), dmean, &c->actor, du, grads, p + a);
  if (use_fsq_) fsq_.Backward(du, c->fsq, du);
  auto dh = c->dh.Get(dim_, n);
  auto dzg = c->dzg.Get(dim_, r * n);
  cross_.Backward(params_, c->h.View(dim_, n), c->zg.View(dim_, r * n), du, &c->cross, dh, dzg,
                  grads);
  pos_g_.Backward(dzg, grads);
  ln_g_.Backward(params_, dzg, c->ln_g, dzg, grads);
  fg_.Backward(params_, c->g_tok.View(g, r * n), dzg, &c->fg, NoGrad<S>(), grads);
  BackwardHistory(c, grads);
}

template <typename S>
void PolicyT<S>::ReserveInference(Index max_batch) {
  RGMT_CHECK(max_batch >= 1) << "max_batch " << max_batch;
  const Index cols = std::min(max_batch, kInferenceChunk);
  const Index width = MaxWidth(layout_);
  ThreadGemmScratch<S>().Reserve(width, width);
  const MatX<S> zeros = MatX<S>::Zero(obs_dim(), cols);
  MatX<S> mean(action_dim(), cols);
  Forward(zeros, &inference_, mean);
}

template <typename S>
void PolicyT<S>::ForwardInference(const MatIn<S>& obs, MatOut<S> mean) {
  RGMT_CHECK(mean.cols() == obs.cols()) << "mean cols " << mean.cols() << " vs " << obs.cols();
  for (Index begin = 0; begin < obs.cols(); begin += kInferenceChunk) {
    const Index count = std::min(kInferenceChunk, obs.cols() - begin);
    Forward(obs.middleCols(begin, count), &inference_, mean.middleCols(begin, count));
  }
}

template <typename S>
void PolicyT<S>::ReserveTraining(Index batch, Cache* cache) const {
  RGMT_CHECK(batch >= 1) << "batch " << batch;
  const Index width = MaxWidth(layout_);
  const Index columns = batch * std::max<Index>({tokens_, io_.ref_tokens, io_.history_length});
  ThreadGemmScratch<S>().Reserve(width, std::max(width, columns));
  const MatX<S> zeros = MatX<S>::Zero(obs_dim(), batch);
  MatX<S> mean(action_dim(), batch);
  Forward(zeros, cache, mean);
  VecX<S> grads = VecX<S>::Zero(num_params());
  Backward(MatX<S>::Zero(action_dim(), batch), VecX<S>::Zero(action_dim()), cache, grads);
}

template <typename S>
void PolicyT<S>::ForwardParallel(const MatIn<S>& obs, MatOut<S> mean,
                                 const ParallelOptions& options, Workspace* ws) const {
  RGMT_CHECK(mean.cols() == obs.cols()) << "mean cols " << mean.cols() << " vs " << obs.cols();
  ws->caches.resize(ResolveThreads(options));
  ForEachChunk(
      obs.cols(), WithConstantWeights(options, params_), [&](int t, Index begin, Index count) {
        Forward(obs.middleCols(begin, count), &ws->caches[t], mean.middleCols(begin, count));
      });
}

template <typename S>
double PolicyT<S>::ForwardBackward(const MatIn<S>& obs, const LossFn& loss, VecOut<S> grads,
                                   const ParallelOptions& options, Workspace* ws) const {
  RGMT_CHECK(grads.size() == num_params()) << "grads " << grads.size();
  const int threads = ResolveThreads(options);
  ws->caches.resize(threads);
  ws->mean.resize(threads);
  ws->dmean.resize(threads);
  ws->dlog_std.resize(threads);
  const Index a = action_dim();
  return SlotParallelGradient<S>(
      obs.cols(), num_params(), WithConstantWeights(options, params_), &ws->slot_grads, grads,
      [&](int t, Index begin, Index count, VecOut<S> slot_grad) {
        auto mean = ws->mean[t].Get(a, count);
        Forward(obs.middleCols(begin, count), &ws->caches[t], mean);
        auto dmean = ws->dmean[t].Get(a, count);
        dmean.setZero();
        ws->dlog_std[t].setZero(a);
        const double l = loss(begin, mean, log_std(), dmean, ws->dlog_std[t]);
        Backward(dmean, ws->dlog_std[t], &ws->caches[t], slot_grad);
        return l;
      });
}

template <typename S>
double PolicyT<S>::ForwardMacsPerSample() const {
  const Index h = io_.history_length, r = io_.ref_tokens;
  double macs = fo_.ForwardMacs(h) + hist_.ForwardMacs(1) + fg_.ForwardMacs(r) +
                cross_.ForwardMacs(1, 1, r) + actor_.ForwardMacs(1);
  if (!unified_) macs += fa_.ForwardMacs(h);
  return macs;
}

template <typename S>
double PolicyT<S>::TrainMacsPerSample() const {
  // Backward is twice the forward (input and weight gradients) minus the input gradients
  // nobody needs: the encoders' first layers and the actor's [o_t, a_{t-1}] rows.
  const Index h = io_.history_length, r = io_.ref_tokens;
  double skipped =
      fo_.layers().front().ForwardMacs(h) + fg_.layers().front().ForwardMacs(r) +
      static_cast<double>(io_.prop_dim + io_.action_dim) * actor_.layers().front().out();
  if (!unified_) skipped += fa_.layers().front().ForwardMacs(h);
  return 3 * ForwardMacsPerSample() - skipped;
}

template class PolicyT<float>;
template class PolicyT<double>;

}  // namespace rgmt::nn
