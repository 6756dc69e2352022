#include "learner/ppo_learner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>

#include "common/nn/gaussian.h"
#include "common/nn/losses.h"
#include "common/util/files.h"
#include "common/util/random.h"
#include "learner/gae.h"
#include "learner/minibatch.h"
#include "learner/star_json.h"

namespace rgmt::learner {
namespace {

// dst = the columns idx of src, copied on `threads` threads (a copy: the same bits on any).
void Gather(const Eigen::MatrixXf& src, const std::vector<int32_t>& idx, Eigen::MatrixXf* dst,
            int threads) {
  const auto n = static_cast<Eigen::Index>(idx.size());
  dst->resize(src.rows(), n);
  constexpr Eigen::Index kFloatsPerThread = 1 << 16;  // below, one thread copies it all
  threads = static_cast<int>(
      std::clamp<Eigen::Index>(src.rows() * n / kFloatsPerThread, 1, std::max(1, threads)));
#pragma omp parallel for schedule(static) num_threads(threads)
  for (Eigen::Index k = 0; k < n; ++k) dst->col(k) = src.col(idx[static_cast<size_t>(k)]);
}

void Gather(std::span<const float> src, const std::vector<int32_t>& idx, Eigen::VectorXf* dst) {
  dst->resize(static_cast<Eigen::Index>(idx.size()));
  for (size_t k = 0; k < idx.size(); ++k) (*dst)[static_cast<Eigen::Index>(k)] = src[idx[k]];
}

// The running input statistics Checkpoint() writes; nothing changes on error.
Status ReadMoments(const nn::WeightsFile& file, const std::string& source,
                   nn::RunningMoments* actor, nn::RunningMoments* critic) {
  nn::RunningMoments a = *actor, c = *critic;
  for (const auto& [name, moments] :
       {std::pair<const char*, nn::RunningMoments*>("actor", &a), {"critic", &c}}) {
    if (moments->dim() == 0) continue;
    const nn::WeightsBlock* block =
        file.FindBlock(std::string("learner.") + name + "_input_moments");
    const std::optional<double> count =
        file.GetDouble(std::string("learner.") + name + "_input_count");
    if (block == nullptr || !count) {
      return InvalidArgumentError(source + ": no " + name +
                                  " input statistics (empirical_normalization is on)");
    }
    RGMT_RETURN_IF_ERROR(moments->Restore(*count, block->data).WithPrefix(source + ": " + name));
  }
  *actor = std::move(a);
  *critic = std::move(c);
  return OkStatus();
}

}  // namespace

std::vector<uint8_t> ValidTransitions(const RolloutStorage& s) {
  const int E = s.num_envs(), T = s.horizon();
  std::vector<uint8_t> valid(static_cast<size_t>(s.size()), 1);
  for (int e = 0; e < E; ++e) {
    // Walk backwards: a failure invalidates its fragment, back to the previous termination.
    bool in_failed_fragment = false;
    for (int t = T - 1; t >= 0; --t) {
      const int i = s.Index(t, e);
      const bool ends = s.failure()[i] || s.timeout()[i] || s.diverged()[i];
      if (ends) in_failed_fragment = s.failure()[i] != 0;
      if (in_failed_fragment) valid[i] = 0;
    }
  }
  return valid;
}

PpoLearner::PpoLearner(const LearnerOptions& options, VariantSettings settings)
    : options_(options),
      settings_(std::move(settings)),
      storage_(options.num_envs, options.config.ppo().horizon(), options.io.obs_dim(),
               options.critic_dim, options.io.action_dim),
      schedule_(options.config.ppo().learning_rate(),
                AdaptiveKlOptions::FromConfig(options.config.ppo())),
      weight_(PaceOptions::FromConfig(options.config.pace()), settings_.lambda_mode) {
  parallel_.threads = options.config.runtime().threads();
  parallel_.chunk_size = options.config.runtime().learner_chunk_size();
  parallel_.slots = options.config.runtime().learner_max_slots();
  parallel_.group = options.group;
  parallel_.precision = nn::LearnerPrecisionOf(options.config.runtime());
}

StatusOr<std::unique_ptr<PpoLearner>> PpoLearner::Create(const LearnerOptions& options) {
  if (options.num_envs < 1)
    return InvalidArgumentError("learner: num_envs (" + std::to_string(options.num_envs) +
                                ") must be >= 1");
  if (options.critic_dim < 1) return InvalidArgumentError("learner: critic_dim must be >= 1");
  RGMT_ASSIGN_OR_RETURN(VariantSettings settings,
                        SettingsForVariant(options.config.variant(), options.config.pace()));
  nn::SetGemmBackend(nn::GemmBackendOf(options.config.runtime()));
  if (Status s = nn::GemmPrecisionStatus(nn::LearnerPrecisionOf(options.config.runtime()));
      !s.ok()) {
    return FailedPreconditionError("runtime.learner_precision: " + s.message());
  }
  std::unique_ptr<PpoLearner> l(new PpoLearner(options, std::move(settings)));
  const uint64_t seed = options.config.seed();
  RGMT_ASSIGN_OR_RETURN(
      l->policy_, nn::Policy::Create(options.config.policy(), options.io, SplitMix64(seed ^ 0xA1)));
  l->critic_ = std::make_unique<nn::Critic>(l->policy_->config(), options.critic_dim,
                                            SplitMix64(seed ^ 0xC1));
  const config::PpoConfig& ppo = options.config.ppo();
  nn::AdamOptions adam;
  adam.learning_rate = ppo.learning_rate();
  adam.beta1 = ppo.adam_beta1();
  adam.beta2 = ppo.adam_beta2();
  adam.eps = ppo.adam_eps();
  adam.threads = options.config.runtime().threads();
  l->actor_adam_ = std::make_unique<nn::Adam>(l->policy_->num_params(), adam);
  l->critic_adam_ = std::make_unique<nn::Adam>(l->critic_->num_params(), adam);
  l->actor_moments_ = nn::RunningMoments(l->policy_->input_norm().dim());
  l->critic_moments_ = nn::RunningMoments(l->critic_->input_norm().dim());
  return l;
}

void PpoLearner::UpdateInputNormalization() {
  const RolloutStorage& s = storage_;
  const nn::InputNorm<float>& an = policy_->input_norm();
  if (an.dim() > 0) {
    const nn::PolicyIo& io = options_.io;
    Eigen::MatrixXf x(io.prop_dim + io.action_dim, s.size());
    x.topRows(io.prop_dim) = s.actor_obs().middleRows(io.o_t_offset(), io.prop_dim);
    x.bottomRows(io.action_dim) = s.actor_obs().middleRows(io.a_prev_offset(), io.action_dim);
    actor_moments_.Add(x);
    an.Set(actor_moments_.mean(), actor_moments_.variance(), policy_->params());
  }
  const nn::InputNorm<float>& cn = critic_->input_norm();
  if (cn.dim() > 0) {
    critic_moments_.Add(s.critic_obs());
    cn.Set(critic_moments_.mean(), critic_moments_.variance(), critic_->params());
  }
}

void PpoLearner::MomentsFromNetworks(double count) {
  auto from = [count](const nn::InputNorm<float>& norm, const Eigen::VectorXf& params,
                      nn::RunningMoments* m) {
    if (norm.dim() == 0) return;
    const Eigen::VectorXd mean = norm.mean(params).cast<double>();
    Eigen::VectorXf state(2 * norm.dim());
    for (Eigen::Index i = 0; i < norm.dim(); ++i) {
      const double sd =
          std::max(0.0, 1.0 / static_cast<double>(norm.inv_std(params)[i]) - nn::kNormStdEps);
      state[i] = static_cast<float>(mean[i]);
      state[norm.dim() + i] = static_cast<float>(sd * sd * count);
    }
    RGMT_CHECK(m->Restore(count, state).ok());
  };
  from(policy_->input_norm(), policy_->params(), &actor_moments_);
  from(critic_->input_norm(), critic_->params(), &critic_moments_);
}

void PpoLearner::SetNumEnvs(int num_envs) {
  RGMT_CHECK(num_envs >= 1) << "num_envs " << num_envs;
  if (num_envs == storage_.num_envs()) return;
  storage_ = RolloutStorage(num_envs, storage_.horizon(), storage_.obs_dim(), storage_.critic_dim(),
                            storage_.action_dim());
  options_.num_envs = num_envs;
}

Status PpoLearner::InitFromBase(const nn::WeightsFile& base, const std::string& source) {
  const bool has_critic = base.FindBlock("critic") != nullptr;
  RGMT_RETURN_IF_ERROR(
      nn::LoadNetworks(base, source, policy_.get(), has_critic ? critic_.get() : nullptr));
  reference_ = std::make_unique<nn::Policy>(policy_->config(), policy_->io(), 0);
  reference_->params() = policy_->params();
  // The base's running statistics go on from where Stage I left them; a plain policy file
  // has only the normalisation itself: it then moves as if it came from one large batch.
  if (!ReadMoments(base, source, &actor_moments_, &critic_moments_).ok()) MomentsFromNetworks(1e6);
  return OkStatus();
}

// Per-slot statistics written by the concurrent loss callbacks, summed afterwards.
struct PpoLearner::ChunkStats {
  double surrogate = 0, entropy = 0, kl = 0, clipped = 0, value = 0, l_con = 0;
};

// Wall time split into the UpdateStats.seconds_* buckets.
class PpoLearner::UpdateTimer {
 public:
  UpdateTimer() : start_(Clock::now()), mark_(start_) {}
  // Adds the time since the last lap to *into.
  void Lap(double* into) {
    const Clock::time_point now = Clock::now();
    *into += std::chrono::duration<double>(now - mark_).count();
    mark_ = now;
  }
  double Total() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_, mark_;
};

// What steps 3 and 4 share: the role indices, the mini-batch plan (STAR's or the plain
// partition), pi_ref's actions on the consolidation states, and the epochs' sums.
struct PpoLearner::UpdatePlan {
  std::vector<int32_t> acq, con;
  int K = 1;
  double lambda = 0;
  std::unique_ptr<StarPlan> star;
  std::unique_ptr<StarMiniBatchSampler> star_sampler;
  bool use_lcon = false;
  Eigen::MatrixXf ref_mean;                // pi_ref's actions, one column per consolidation index
  std::vector<int32_t> con_column;         // storage index -> column of ref_mean, or -1
  std::vector<MiniBatch> all_acq_batches;  // kept for the inspection file only
  // Mini-batch buffers, resized per step.
  Eigen::MatrixXf obs_b, crit_b, act_b, mean_b, std_b, con_obs_b, con_ref_b;
  Eigen::VectorXf oldlp_b, adv_b, ret_b, val_b;
  Eigen::VectorXf actor_grads, critic_grads;
  // Sums over the mini-batch steps.
  double sum_kl = 0, sum_surr = 0, sum_value = 0, sum_entropy = 0, sum_clipped = 0, sum_lcon = 0,
         sum_norm = 0;
  double sum_lr = 0;
  int64_t clip_den = 0;
  int steps = 0;
};

UpdateStats PpoLearner::Update(const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs,
                               std::span<const double> acq_bin_probs) {
  UpdateStats st;
  UpdateTimer timer;
  ValuesAndGae(last_critic_obs, &st);  // 1
  UpdatePlan plan;
  plan.lambda = PaceWeight(&st);               // 2
  PlanMiniBatches(acq_bin_probs, &plan, &st);  // 3
  ConsolidationTargets(&plan);
  timer.Lap(&st.seconds_prepare);
  std::mt19937_64 rng(
      SplitMix64(options_.config.seed() * 0x5851f42d4c957f2dULL + static_cast<uint64_t>(version_)));
  for (int epoch = 0; epoch < options_.config.ppo().num_epochs(); ++epoch) {  // 4
    RunEpoch(epoch, &rng, &plan, &timer, &st);
  }
  ++version_;
  st.update = version_;
  Summarize(plan, &st);
  timer.Lap(&st.seconds_prepare);  // the statistics after the steps
  UpdateInputNormalization();
  timer.Lap(&st.seconds_normalization);
  if (options_.inspect_update == version_ && !options_.inspect_path.empty())
    WriteInspection(plan, st);
  st.seconds_total = timer.Total();
  return st;
}

void PpoLearner::ValuesAndGae(const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs,
                              UpdateStats* st) {
  RolloutStorage& s = storage_;
  const int N = s.size();
  Eigen::MatrixXf v(1, N), last(1, s.num_envs());
  critic_->ForwardParallel(s.critic_obs(), v, parallel_, &critic_ws_);
  critic_->ForwardParallel(last_critic_obs, last, parallel_, &critic_ws_);
  std::span<float> values = s.mutable_values();
  for (int i = 0; i < N; ++i) values[i] = v(0, i);
  s.SetLastValues(last.row(0).transpose());
  RGMT_CHECK(s.complete()) << "Update on a rollout with unwritten steps or envs";
  const GaeStats gae = ComputeGae(GaeInputsFrom(s), GaeOptions::FromConfig(options_.config.ppo()),
                                  s.advantages(), s.returns());
  st->failures = gae.failures;
  st->timeouts = gae.timeouts;
  st->diverged = gae.diverged;
}

double PpoLearner::PaceWeight(UpdateStats* st) {
  const RolloutStorage& s = storage_;
  const std::vector<uint8_t> valid = ValidTransitions(s);
  const RoleCounts all = CountRoleSamples(s.roles());
  const RoleCounts counts = CountRoleSamples(s.roles(), valid);
  st->acquisition_samples = all.acquisition;
  st->consolidation_samples = all.consolidation;
  st->valid_acquisition = counts.acquisition;
  st->valid_consolidation = counts.consolidation;
  const double lambda = settings_.has_consolidation_envs ? weight_.Update(counts) : 0.0;
  st->lambda_con = lambda;
  st->rho = weight_.rho();
  st->rho_bar = weight_.rho_bar();
  return lambda;
}

void PpoLearner::PlanMiniBatches(std::span<const double> acq_bin_probs, UpdatePlan* plan,
                                 UpdateStats* st) {
  RolloutStorage& s = storage_;
  const int N = s.size();
  plan->acq = s.RoleIndices(Role::kAcquisition);
  plan->con = s.RoleIndices(Role::kConsolidation);
  plan->K = options_.config.ppo().num_mini_batches();
  if (settings_.use_star && !plan->acq.empty()) {
    // w = B p_b over the acquisition table; consolidation transitions (not in D, their bins
    // index the consolidation layout) are mapped to bin 0 and never read.
    std::vector<int32_t> acq_bins(s.bins().begin(), s.bins().end());
    for (int i = 0; i < N; ++i) {
      if (s.roles()[i] != static_cast<uint8_t>(Role::kAcquisition)) acq_bins[i] = 0;
    }
    std::vector<float> w(static_cast<size_t>(N), 1.0f);
    DifficultyWeights(acq_bins, acq_bin_probs, options_.num_acquisition_bins, w);
    plan->star = std::make_unique<StarPlan>(
        PlanStar(StarInputsFrom(s, w), StarOptions::FromConfig(options_.config.star()),
                 s.normalized_advantages()));
    plan->star_sampler = std::make_unique<StarMiniBatchSampler>(*plan->star, plan->K);
    st->star_pool = static_cast<int64_t>(plan->star->pool.size());
  } else {
    NormalizeAdvantages(s.advantages(), s.roles(), static_cast<uint8_t>(Role::kAcquisition),
                        options_.config.star().advantage_eps(), s.normalized_advantages());
  }
}

void PpoLearner::ConsolidationTargets(UpdatePlan* plan) {
  const RolloutStorage& s = storage_;
  plan->con_column.assign(static_cast<size_t>(s.size()), -1);
  plan->use_lcon = plan->lambda > 0 && !plan->con.empty() && reference_ != nullptr;
  if (!plan->use_lcon) return;
  Eigen::MatrixXf con_obs;
  Gather(s.actor_obs(), plan->con, &con_obs, nn::ResolveThreads(parallel_));
  plan->ref_mean.resize(policy_->action_dim(), static_cast<Eigen::Index>(plan->con.size()));
  reference_->ForwardParallel(con_obs, plan->ref_mean, parallel_, &reference_ws_);
  for (size_t k = 0; k < plan->con.size(); ++k)
    plan->con_column[plan->con[k]] = static_cast<int32_t>(k);
}

void PpoLearner::RunEpoch(int epoch, std::mt19937_64* rng, UpdatePlan* plan, UpdateTimer* timer,
                          UpdateStats* st) {
  std::vector<MiniBatch> acq_batches, con_batches;
  if (plan->star_sampler)
    plan->star_sampler->NextEpoch(epoch, *rng, &acq_batches);
  else
    PartitionMiniBatches(plan->acq, plan->K, epoch, *rng, &acq_batches);
  PartitionMiniBatches(plan->con, plan->K, epoch, *rng, &con_batches);
  if (options_.inspect_update == version_ + 1) {
    plan->all_acq_batches.insert(plan->all_acq_batches.end(), acq_batches.begin(),
                                 acq_batches.end());
  }
  for (int k = 0; k < plan->K; ++k) {
    const std::vector<int32_t>& ia = acq_batches[k].indices;
    const std::vector<int32_t>& ic = con_batches[k].indices;
    if (ia.empty() && (ic.empty() || !plan->use_lcon)) continue;
    plan->actor_grads.setZero(policy_->num_params());
    plan->critic_grads.setZero(critic_->num_params());
    const double kl = ia.empty() ? 0.0 : AcquisitionGradients(ia, plan, timer, st);
    if (plan->use_lcon && !ic.empty()) ConsolidationGradients(ic, plan, timer, st);
    OptimizerStep(!ia.empty(), kl, plan);
    timer->Lap(&st->seconds_optimizer);
  }
}

double PpoLearner::AcquisitionGradients(const std::vector<int32_t>& ia, UpdatePlan* p,
                                        UpdateTimer* timer, UpdateStats* st) {
  const RolloutStorage& s = storage_;
  const config::PpoConfig& ppo = options_.config.ppo();
  const double M = static_cast<double>(ia.size());
  const nn::ParallelOptions par = nn::ForBatch(parallel_, static_cast<Eigen::Index>(ia.size()));
  std::vector<ChunkStats> cs(static_cast<size_t>(par.slots));
  auto stats_of = [&](Eigen::Index begin) -> ChunkStats& {
    return cs[static_cast<size_t>(
        nn::SlotOf(begin, static_cast<Eigen::Index>(ia.size()), par.slots))];
  };
  const int threads = nn::ResolveThreads(parallel_);
  Gather(s.actor_obs(), ia, &p->obs_b, threads);
  Gather(s.critic_obs(), ia, &p->crit_b, threads);
  Gather(s.actions(), ia, &p->act_b, threads);
  Gather(s.action_mean(), ia, &p->mean_b, threads);
  Gather(s.action_std(), ia, &p->std_b, threads);
  Gather(s.log_prob(), ia, &p->oldlp_b);
  Gather(s.normalized_advantages(), ia, &p->adv_b);
  Gather(s.returns(), ia, &p->ret_b);
  Gather(s.values(), ia, &p->val_b);
  timer->Lap(&st->seconds_gather);
  const double clip = ppo.clip_param();
  const double value_clip = ppo.clipped_value_loss() ? ppo.value_clip() : 0.0;
  const Eigen::VectorXf old_log_std = p->std_b.col(0).array().log().matrix();
  auto ppo_loss = [&](Eigen::Index begin, const nn::MatIn<float>& mean,
                      const nn::VecIn<float>& log_std, nn::MatOut<float> dmean,
                      nn::VecOut<float> dlog_std) -> double {
    const Eigen::Index n = mean.cols();
    const Eigen::VectorXf w = Eigen::VectorXf::Constant(n, static_cast<float>(1.0 / M));
    const double surr = nn::PpoSurrogateLoss<float>(
        mean, log_std, p->act_b.middleCols(begin, n), p->oldlp_b.segment(begin, n),
        p->adv_b.segment(begin, n), w, clip, dmean, dlog_std);
    const double ent = nn::EntropyLoss<float>(log_std, -ppo.entropy_coef() * n / M, dlog_std);
    Eigen::VectorXf logp(n), klv(n);
    nn::GaussianLogProb<float>(mean, log_std, p->act_b.middleCols(begin, n), logp);
    nn::GaussianKl<float>(p->mean_b.middleCols(begin, n), old_log_std, mean, log_std, klv);
    ChunkStats& c = stats_of(begin);
    c.surrogate += surr;
    c.entropy += nn::GaussianEntropy<float>(log_std) * n / M;
    c.kl += klv.cast<double>().sum() / M;
    for (Eigen::Index i = 0; i < n; ++i) {
      c.clipped +=
          std::fabs(std::exp(static_cast<double>(logp[i]) - p->oldlp_b[begin + i]) - 1.0) > clip;
    }
    return surr + ent;
  };
  policy_->ForwardBackward(p->obs_b, ppo_loss, p->actor_grads, par, &policy_ws_);
  auto value_loss = [&](Eigen::Index begin, const nn::VecIn<float>& value,
                        nn::VecOut<float> dvalue) -> double {
    const Eigen::Index n = value.size();
    const Eigen::VectorXf w =
        Eigen::VectorXf::Constant(n, static_cast<float>(ppo.value_loss_coef() / M));
    const double l = nn::ValueLoss<float>(value, p->val_b.segment(begin, n),
                                          p->ret_b.segment(begin, n), w, value_clip, dvalue);
    stats_of(begin).value += ppo.value_loss_coef() > 0 ? l / ppo.value_loss_coef() : 0;
    return l;
  };
  critic_->ForwardBackward(p->crit_b, value_loss, p->critic_grads, par, &critic_ws_);
  SumOverRanks(&cs);
  timer->Lap(&st->seconds_forward_backward);
  double kl = 0;
  for (const ChunkStats& c : cs) {
    p->sum_surr += c.surrogate;
    p->sum_value += c.value;
    p->sum_entropy += c.entropy;
    kl += c.kl;
    p->sum_clipped += c.clipped;
  }
  p->clip_den += static_cast<int64_t>(ia.size());
  return kl;
}

void PpoLearner::ConsolidationGradients(const std::vector<int32_t>& ic, UpdatePlan* p,
                                        UpdateTimer* timer, UpdateStats* st) {
  Gather(storage_.actor_obs(), ic, &p->con_obs_b, nn::ResolveThreads(parallel_));
  timer->Lap(&st->seconds_gather);
  p->con_ref_b.resize(policy_->action_dim(), static_cast<Eigen::Index>(ic.size()));
  for (size_t j = 0; j < ic.size(); ++j) {
    p->con_ref_b.col(static_cast<Eigen::Index>(j)) = p->ref_mean.col(p->con_column[ic[j]]);
  }
  const double lambda = p->lambda;
  const double Mc = static_cast<double>(ic.size());
  const Eigen::Index n_con = p->con_obs_b.cols();
  const nn::ParallelOptions par = nn::ForBatch(parallel_, n_con);
  std::vector<double> lcon(static_cast<size_t>(par.slots), 0.0);
  auto con_loss = [&](Eigen::Index begin, const nn::MatIn<float>& mean, const nn::VecIn<float>&,
                      nn::MatOut<float> dmean, nn::VecOut<float>) -> double {
    const Eigen::Index n = mean.cols();
    const Eigen::VectorXf w = Eigen::VectorXf::Constant(n, static_cast<float>(lambda / Mc));
    const double l =
        nn::ConsolidationLoss<float>(mean, p->con_ref_b.middleCols(begin, n), w, dmean);
    lcon[static_cast<size_t>(nn::SlotOf(begin, n_con, par.slots))] += l / lambda;
    return l;
  };
  policy_->ForwardBackward(p->con_obs_b, con_loss, p->actor_grads, par, &consolidation_ws_);
  nn::SumDisjoint(&lcon, parallel_);
  timer->Lap(&st->seconds_forward_backward);
  for (double v : lcon) p->sum_lcon += v;
}

void PpoLearner::OptimizerStep(bool has_acquisition, double kl, UpdatePlan* p) {
  const config::PpoConfig& ppo = options_.config.ppo();
  std::vector<nn::VecOut<float>> grads{p->actor_grads, p->critic_grads};
  p->sum_norm += nn::ClipGradNorm(grads, ppo.max_grad_norm(), options_.config.runtime().threads());
  if (has_acquisition && ppo.schedule() == config::ADAPTIVE_KL) {
    const double lr = schedule_.Update(kl);
    actor_adam_->set_learning_rate(lr);
    critic_adam_->set_learning_rate(lr);
  }
  p->sum_kl += kl;
  p->sum_lr += actor_adam_->learning_rate();
  actor_adam_->Step(policy_->params(), p->actor_grads);
  critic_adam_->Step(critic_->params(), p->critic_grads);
  ++p->steps;
}

void PpoLearner::SumOverRanks(std::vector<ChunkStats>* cs) const {
  if (parallel_.group == nullptr) return;
  std::vector<double> flat;
  for (const ChunkStats& c : *cs)
    flat.insert(flat.end(), {c.surrogate, c.entropy, c.kl, c.clipped, c.value, c.l_con});
  nn::SumDisjoint(&flat, parallel_);
  for (size_t i = 0; i < cs->size(); ++i) {
    const double* f = &flat[6 * i];
    (*cs)[i] = {f[0], f[1], f[2], f[3], f[4], f[5]};
  }
}

void PpoLearner::Summarize(const UpdatePlan& p, UpdateStats* st) const {
  const RolloutStorage& s = storage_;
  const double n_steps = std::max(1, p.steps);
  st->policy_loss = p.sum_surr / n_steps;
  st->value_loss = p.sum_value / n_steps;
  st->entropy = p.sum_entropy / n_steps;
  st->kl = p.sum_kl / n_steps;
  st->l_con = p.sum_lcon / n_steps;
  st->grad_norm = p.sum_norm / n_steps;
  st->clip_fraction = p.clip_den ? p.sum_clipped / static_cast<double>(p.clip_den) : 0.0;
  st->learning_rate = actor_adam_->learning_rate();
  st->mean_learning_rate = p.steps > 0 ? p.sum_lr / p.steps : st->learning_rate;
  st->action_std = policy_->log_std().array().exp().mean();

  // Explained variance and means over the acquisition transitions.
  double sr = 0, sr2 = 0, sd = 0, sd2 = 0, sv = 0, sa = 0;
  for (int32_t i : p.acq) {
    const double r = s.returns()[i], v = s.values()[i];
    sr += r;
    sr2 += r * r;
    sd += r - v;
    sd2 += (r - v) * (r - v);
    sv += v;
    sa += s.advantages()[i];
  }
  if (p.acq.empty()) return;
  const double n = static_cast<double>(p.acq.size());
  const double var_r = sr2 / n - (sr / n) * (sr / n);
  const double var_d = sd2 / n - (sd / n) * (sd / n);
  st->explained_variance = var_r > 1e-12 ? 1.0 - var_d / var_r : 0.0;
  st->mean_return = sr / n;
  st->mean_value = sv / n;
  st->mean_advantage = sa / n;
}

void PpoLearner::WriteInspection(const UpdatePlan& p, const UpdateStats& st) const {
  const std::string json =
      "{\"update\": " + std::to_string(version_) + ", \"rho\": " + std::to_string(st.rho) +
      ", \"rho_bar\": " + std::to_string(st.rho_bar) +
      ", \"lambda_con\": " + std::to_string(st.lambda_con) +
      ", \"losses\": {\"policy\": " + std::to_string(st.policy_loss) +
      ", \"value\": " + std::to_string(st.value_loss) +
      ", \"entropy\": " + std::to_string(st.entropy) + ", \"l_con\": " + std::to_string(st.l_con) +
      ", \"kl\": " + std::to_string(st.kl) + "}, \"star\": " +
      (p.star ? StarPlanToJson(*p.star, p.all_acq_batches) : std::string("null")) + "}\n";
  (void)WriteFileAtomic(options_.inspect_path, json);
}

nn::WeightsFile PpoLearner::Checkpoint() const {
  nn::WeightsFile file = nn::MakeWeightsFile(*policy_, critic_.get());
  nn::AddAdamState("actor", *actor_adam_, &file);
  nn::AddAdamState("critic", *critic_adam_, &file);
  if (reference_) {
    nn::WeightsFile ref = nn::MakeWeightsFile(*reference_, nullptr);
    ref.blocks[0].name = "reference";
    file.blocks.push_back(std::move(ref.blocks[0]));
  }
  file.SetInt("learner.version", version_);
  file.SetDouble("learner.lr", schedule_.lr());
  file.SetDouble("learner.rho", weight_.rho());
  file.SetDouble("learner.rho_bar", weight_.rho_bar());
  file.SetInt("learner.pace_updates", weight_.updates());
  for (const auto& [name, moments] :
       {std::pair<const char*, const nn::RunningMoments*>("actor", &actor_moments_),
        {"critic", &critic_moments_}}) {
    if (moments->dim() == 0) continue;
    nn::WeightsBlock block;
    block.name = std::string("learner.") + name + "_input_moments";
    block.data = moments->State();
    file.blocks.push_back(std::move(block));
    file.SetDouble(std::string("learner.") + name + "_input_count", moments->count());
  }
  return file;
}

Status PpoLearner::Restore(const nn::WeightsFile& file, const std::string& source) {
  auto version = file.GetInt("learner.version");
  auto lr = file.GetDouble("learner.lr");
  auto rho = file.GetDouble("learner.rho");
  auto rho_bar = file.GetDouble("learner.rho_bar");
  auto pace_updates = file.GetInt("learner.pace_updates");
  if (!version || !lr || !rho || !rho_bar || !pace_updates) {
    return InvalidArgumentError(source + ": not a learner checkpoint (learner.* counters missing)");
  }
  if (file.FindBlock("critic") == nullptr)
    return InvalidArgumentError(source + ": checkpoint has no critic");
  const nn::WeightsBlock* ref = file.FindBlock("reference");
  if (ref != nullptr && ref->data.size() != policy_->num_params()) {
    return InvalidArgumentError(source + ": reference policy has " +
                                std::to_string(ref->data.size()) + " parameters, expected " +
                                std::to_string(policy_->num_params()));
  }
  // Load into copies first so that nothing changes on error.
  nn::Policy actor(policy_->config(), policy_->io(), 0);
  nn::Critic critic(policy_->config(), critic_->input_dim(), 0);
  RGMT_RETURN_IF_ERROR(nn::LoadNetworks(file, source, &actor, &critic));
  nn::Adam actor_adam(*actor_adam_), critic_adam(*critic_adam_);
  RGMT_RETURN_IF_ERROR(nn::LoadAdamState(file, source, "actor", &actor_adam));
  RGMT_RETURN_IF_ERROR(nn::LoadAdamState(file, source, "critic", &critic_adam));
  nn::RunningMoments actor_moments = actor_moments_, critic_moments = critic_moments_;
  RGMT_RETURN_IF_ERROR(ReadMoments(file, source, &actor_moments, &critic_moments));
  policy_->params() = actor.params();
  critic_->params() = critic.params();
  *actor_adam_ = actor_adam;
  *critic_adam_ = critic_adam;
  if (ref != nullptr) {
    reference_ = std::make_unique<nn::Policy>(policy_->config(), policy_->io(), 0);
    reference_->params() = ref->data;
  }
  actor_moments_ = std::move(actor_moments);
  critic_moments_ = std::move(critic_moments);
  version_ = *version;
  schedule_.set_lr(*lr);
  weight_.Restore(*rho, *rho_bar, *pace_updates);
  return OkStatus();
}

}  // namespace rgmt::learner
