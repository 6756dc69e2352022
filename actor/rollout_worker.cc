#include "actor/rollout_worker.h"

#include <chrono>

#include "common/nn/gaussian.h"

namespace rgmt::actor {
namespace {

using Clock = std::chrono::steady_clock;

double Elapsed(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

void Trajectory::Resize(int envs, int steps, int obs_dim, int critic_dim, int action_dim) {
  num_envs = envs;
  horizon = steps;
  const Eigen::Index n = static_cast<Eigen::Index>(envs) * steps;
  actor_obs.resize(obs_dim, n);
  critic_obs.resize(critic_dim, n);
  actions.resize(action_dim, n);
  mean.resize(action_dim, n);
  std.resize(action_dim, n);
  log_prob.resize(n);
  reward.resize(n);
  for (auto* v : {&failure, &timeout, &diverged, &role}) v->assign(static_cast<size_t>(n), 0);
  clip.assign(static_cast<size_t>(n), 0);
  bin.assign(static_cast<size_t>(n), 0);
  last_critic_obs.resize(critic_dim, envs);
  episodes.clear();
  term_sum.fill(0.0);
  term_count = 0;
}

StatusOr<std::unique_ptr<RolloutWorker>> RolloutWorker::Create(
    const WorkerOptions& options, std::shared_ptr<const motion::MotionLibrary> library,
    std::vector<motion::ClipRef> acquisition_clips,
    std::vector<motion::ClipRef> consolidation_clips, const nn::Policy& policy_prototype) {
  if (options.horizon < 1)
    return InvalidArgumentError("horizon (" + std::to_string(options.horizon) + ") must be >= 1");
  std::unique_ptr<RolloutWorker> w(new RolloutWorker());
  w->options_ = options;
  RGMT_ASSIGN_OR_RETURN(w->env_, env::BatchedEnv::Create(options.env, std::move(library),
                                                         std::move(acquisition_clips),
                                                         std::move(consolidation_clips)));
  if (policy_prototype.obs_dim() != w->env_->layout().actor_dim()) {
    return InvalidArgumentError("policy takes " + std::to_string(policy_prototype.obs_dim()) +
                                " observation values, the environment makes " +
                                std::to_string(w->env_->layout().actor_dim()));
  }
  w->policy_ = std::make_unique<nn::Policy>(policy_prototype.config(), policy_prototype.io(), 0);
  w->policy_->params() = policy_prototype.params();
  const int E = options.env.num_envs;
  w->policy_->ReserveInference(E);
  w->rng_.seed(options.env.seed * 0x9e3779b97f4a7c15ULL +
               static_cast<uint64_t>(options.env.first_env_index) + 17);
  w->mean_.resize(env::kActionDim, E);
  w->noise_.resize(env::kActionDim, E);
  w->actions_.resize(env::kActionDim, E);
  w->log_prob_.resize(E);
  return w;
}

void RolloutWorker::SetWeights(const Eigen::VectorXf& params, int64_t version) {
  RGMT_CHECK(params.size() == policy_->num_params())
      << "params " << params.size() << " != " << policy_->num_params();
  policy_->params() = params;
  version_ = version;
  env_->SetRandomizationStrength(env::RampStrength(options_.env.env.randomization(), version));
}

void RolloutWorker::Collect(Trajectory* out) {
  env::BatchedEnv& env = *env_;
  const int E = env.num_envs(), T = options_.horizon;
  out->Resize(E, T, env.layout().actor_dim(), env.layout().critic_dim(), env::kActionDim);
  out->policy_version = version_;
  const Eigen::VectorXf log_std = policy_->log_std();
  const Eigen::VectorXf stdv = log_std.array().exp();
  std::normal_distribution<float> normal(0.f, 1.f);
  for (int t = 0; t < T; ++t) {
    const Eigen::Index c0 = static_cast<Eigen::Index>(t) * E;
    const Clock::time_point t_record = Clock::now();
    out->actor_obs.middleCols(c0, E) = env.actor_obs();
    out->critic_obs.middleCols(c0, E) = env.critic_obs();
    const Clock::time_point t_inference = Clock::now();
    policy_->ForwardInference(env.actor_obs(), mean_);
    for (Eigen::Index i = 0; i < noise_.size(); ++i) noise_.data()[i] = normal(rng_);
    nn::GaussianSample<float>(mean_, log_std, noise_, actions_);
    nn::GaussianLogProb<float>(mean_, log_std, actions_, log_prob_);
    const Clock::time_point t_copy = Clock::now();
    inference_s_ += Elapsed(t_inference, t_copy);
    out->actions.middleCols(c0, E) = actions_;
    out->mean.middleCols(c0, E) = mean_;
    out->std.middleCols(c0, E) = stdv.replicate(1, E);
    out->log_prob.segment(c0, E) = log_prob_;
    const Clock::time_point t_step = Clock::now();
    record_s_ += Elapsed(t_record, t_inference) + Elapsed(t_copy, t_step);
    env.Step(actions_);
    if (options_.steps_done != nullptr)
      options_.steps_done->fetch_add(E, std::memory_order_relaxed);
    const Clock::time_point t_rest = Clock::now();
    const env::StepResult& r = env.result();
    out->reward.segment(c0, E) = r.reward;
    for (int e = 0; e < E; ++e) {
      const size_t i = static_cast<size_t>(c0 + e);
      out->failure[i] = r.failure[e];
      out->timeout[i] = r.timeout[e];
      out->diverged[i] = r.diverged[e];
      out->role[i] = static_cast<uint8_t>(env.role(e));
      out->clip[i] = r.clip[e];
      out->bin[i] = r.bin[e];
      if (env.role(e) == env::Role::kAcquisition) {
        for (int k = 0; k < env::kNumRewardTerms; ++k) out->term_sum[k] += r.terms(k, e);
        ++out->term_count;
      }
    }
    out->episodes.insert(out->episodes.end(), r.finished.begin(), r.finished.end());
    record_s_ += Elapsed(t_rest, Clock::now());
  }
  out->last_critic_obs = env.critic_obs();
}

}  // namespace rgmt::actor
