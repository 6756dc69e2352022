// "It learns": the real PpoLearner, fed through the real RolloutStorage, swings up and
// balances a torque-limited MuJoCo pendulum (tests/learner/assets/pendulum.xml, the classic
// Gym pendulum plus a little joint damping) within a bounded number of updates, with a fixed
// seed, on one thread (about 10 s in Release on an idle core; budget < 2 min on CI).
//
// The task (Gym's Pendulum): theta = 0 is upright; every episode starts at a uniform random
// angle in [-pi, pi) and speed in [-1, 1] rad/s and lasts kEpisodeSteps policy steps at
// 20 Hz (10 s); the motor gives at most 2 N m against a gravity torque of up to 5 N m, so
// from hanging the policy has to pump energy in before it can balance. The action is clipped
// to the motor's ctrlrange before it is applied. The cost per step is Gym's,
// theta^2 + 0.1 thetadot^2 + 0.001 torque^2 (theta wrapped to [-pi, pi]), on the state the
// action was taken in; the episode return is minus its sum. Every return this test prints or
// asserts on is in these (Gym's) units.
//
// What the learner sees: reward = -cost * kRewardScale (0.01), so that returns are O(1-10).
// The learner's clipped value loss (ppo.clipped_value_loss, on by default) bounds the critic's
// move per update to clip_param = 0.2 in absolute return units: with returns of O(100)
// (scale 0.1) the critic could not follow the returns once the policy changed, and 1 to 3
// seeds in 8 collapsed into spinning the rod (returns below -2000). With 0.01, 32 of 32
// seeds passed (16 with use_fsq true, 16 false). Every PPO setting is the default.
//
// The network: PolicyIo with one history frame of (cos, sin, thetadot), the previous
// (clipped) action and one constant reference token; a tiny config (PendulumConfig). With
// a single command token the cross-attention's softmax weight is 1 whatever the query, so
// u_t (and FSQ's code of it) is a learned constant and the actor MLP acts on [o_t, a_{t-1}]:
// use_fsq keeps its default (true), which learned as reliably as false (and a little
// better), so the test runs the shipped architecture end to end.
//
// The threshold: the mean return of the episodes completed during the last kLastUpdates
// updates (the stochastic training policy, exploration noise included; about 190 episodes)
// must reach kReturnThreshold = -400 and beat both baselines measured here (uniform random
// torques, and the untrained policy sampling as the collection does, one episode per env from
// the same start states: both about -1500) by kMinMargin = 500. Hanging still costs
// pi^2 = 9.87 per step (about -2000 per episode), so only a policy that swings the rod up and
// holds it in most episodes gets there; trained runs end at -170 to -235 (seeds 1-16) and
// cross -400 around update 60-70 of the 150.
#include <gtest/gtest.h>

#include <mujoco/mujoco.h>
#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "common/nn/gaussian.h"
#include "common/nn/policy.h"
#include "common/sim/model.h"
#include "learner/ppo_learner.h"
#include "learner/rollout_storage.h"
#include "proto/config.pb.h"

#ifndef RGMT_PENDULUM_XML
#error "RGMT_PENDULUM_XML (the path of tests/learner/assets/pendulum.xml) must be defined"
#endif

namespace rgmt::learner {
namespace {

constexpr int kNumEnvs = 64;
constexpr int kEpisodeSteps = 200;     // 10 s at 20 Hz
constexpr int kSubsteps = 5;           // 5 x 0.01 s physics per policy step
constexpr double kRewardScale = 0.01;  // reward seen by the learner = -cost * kRewardScale
constexpr uint64_t kSeed = 7;
constexpr int kMaxUpdates = 150;  // x 64 envs x 24 steps (ppo.horizon) = 230k steps
constexpr int kLastUpdates = 25;
constexpr double kReturnThreshold = -400.0;  // Gym units (see the file comment)
constexpr double kMinMargin = 500.0;
constexpr double kMaxSeconds = 120.0;  // the budget (unsanitized Release builds only)

// Layout of the actor's observation: one frame of (cos, sin, thetadot), one previous action,
// one constant reference token.
nn::PolicyIo PendulumIo() {
  nn::PolicyIo io;
  io.history_length = 1;
  io.prop_dim = 3;
  io.action_dim = 1;
  io.ref_tokens = 1;
  io.ref_dim = 1;
  return io;
}
constexpr int kCriticDim = 3;

double WrapAngle(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);  // [-pi, pi]
}

// A standard normal from two uniforms (Box-Muller): the same numbers on every platform,
// unlike std::normal_distribution.
class Noise {
 public:
  explicit Noise(uint64_t seed) : rng_(seed) {}
  double Uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Normal() {
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 rng_;
};

// E independent pendulums, auto-resetting at the time limit.
class PendulumEnvs {
 public:
  // stagger: env e's first episode is cut short by e / E of its length (and not counted), so
  // that episodes end spread over the updates rather than all at once.
  PendulumEnvs(const mjModel* model, int num_envs, uint64_t seed, bool stagger)
      : model_(model),
        noise_(seed),
        steps_(num_envs, 0),
        returns_(num_envs, 0.0),
        prev_ctrl_(num_envs, 0.0),
        counted_(num_envs, 0) {
    for (int e = 0; e < num_envs; ++e) {
      data_.push_back(sim::MakeData(model));
      Reset(e);
      steps_[e] = stagger ? e * kEpisodeSteps / num_envs : 0;
      counted_[e] = steps_[e] == 0;
    }
  }

  int num_envs() const { return static_cast<int>(data_.size()); }

  // Actor observation (obs_dim x E, per PendulumIo) and critic observation (3 x E).
  void Observe(Eigen::MatrixXf* actor_obs, Eigen::MatrixXf* critic_obs) const {
    for (int e = 0; e < num_envs(); ++e) {
      const mjData* d = data_[e].get();
      const float c = static_cast<float>(std::cos(d->qpos[0]));
      const float s = static_cast<float>(std::sin(d->qpos[0]));
      const float w = static_cast<float>(d->qvel[0]);
      actor_obs->col(e) << c, s, w, static_cast<float>(prev_ctrl_[e]), 1.0f;
      critic_obs->col(e) << c, s, w;
    }
  }

  // Applies ctrl = clip(action, ctrlrange) to env e for one policy step; returns the Gym cost
  // of (state, torque) and sets *timeout / *diverged (the env has then been reset). Adds a
  // finished episode's return to *finished.
  double Step(int e, double action, uint8_t* timeout, uint8_t* diverged,
              std::vector<double>* finished) {
    mjData* d = data_[e].get();
    const double lo = model_->actuator_ctrlrange[0], hi = model_->actuator_ctrlrange[1];
    const double ctrl = std::clamp(action, lo, hi);
    const double torque = ctrl * model_->actuator_gear[0];
    const double theta = WrapAngle(d->qpos[0]);
    const double cost = theta * theta + 0.1 * d->qvel[0] * d->qvel[0] + 0.001 * torque * torque;
    d->ctrl[0] = ctrl;
    for (int k = 0; k < kSubsteps; ++k) mj_step(model_, d);
    prev_ctrl_[e] = ctrl;
    returns_[e] -= cost;
    ++steps_[e];
    *diverged = !std::isfinite(d->qpos[0]) || !std::isfinite(d->qvel[0]) ||
                d->warning[mjWARN_BADQACC].number > 0;
    *timeout = !*diverged && steps_[e] >= kEpisodeSteps;
    if (*timeout && counted_[e]) finished->push_back(returns_[e]);
    if (*timeout || *diverged) {
      Reset(e);
      counted_[e] = 1;
    }
    return cost;
  }

 private:
  void Reset(int e) {
    mjData* d = data_[e].get();
    mj_resetData(model_, d);
    d->qpos[0] = noise_.Uniform(-std::numbers::pi, std::numbers::pi);
    d->qvel[0] = noise_.Uniform(-1.0, 1.0);
    mj_forward(model_, d);
    steps_[e] = 0;
    returns_[e] = 0.0;
    prev_ctrl_[e] = 0.0;
  }

  const mjModel* model_;
  Noise noise_;
  std::vector<sim::DataPtr> data_;
  std::vector<int> steps_;
  std::vector<double> returns_;
  std::vector<double> prev_ctrl_;
  std::vector<uint8_t> counted_;  // 0 while the first (shortened) episode runs
};

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

config::RunConfig PendulumConfig() {
  config::RunConfig c;
  c.set_seed(kSeed);
  c.set_variant(config::STAGE1);
  c.mutable_runtime()->set_threads(1);
  config::PolicyConfig* p = c.mutable_policy();
  for (int v : {3, 16, 16}) p->add_state_encoder_dims(v);
  for (int v : {1, 16, 16}) p->add_action_encoder_dims(v);
  for (int v : {1, 16, 16}) p->add_command_encoder_dims(v);
  for (int v : {64, 64}) p->add_actor_hidden_dims(v);
  for (int v : {64, 64}) p->add_critic_hidden_dims(v);
  p->set_history_layers(1);
  p->set_history_heads(2);
  p->set_history_ff_dim(32);
  p->set_cross_attention_heads(2);
  p->set_fsq_tokens(2);
  p->set_fsq_token_dim(8);
  p->set_use_fsq(true);  // the default (see the file comment)
  return c;
}

// Samples actions = mean + exp(log_std) * N(0, 1) for the E columns of `obs` (the
// collection's exploration; log_prob and std for the storage).
void SampleActions(nn::Policy& policy, const Eigen::MatrixXf& obs, Noise* noise,
                   Eigen::MatrixXf* mean, Eigen::MatrixXf* actions, Eigen::MatrixXf* std_m,
                   Eigen::VectorXf* log_prob) {
  policy.ForwardInference(obs, *mean);
  const Eigen::VectorXf log_std = policy.log_std();
  Eigen::MatrixXf eps(1, obs.cols());
  for (Eigen::Index e = 0; e < obs.cols(); ++e) eps(0, e) = static_cast<float>(noise->Normal());
  nn::GaussianSample<float>(*mean, log_std, eps, *actions);
  nn::GaussianLogProb<float>(*mean, log_std, *actions, *log_prob);
  std_m->row(0).setConstant(std::exp(log_std[0]));
}

// One full episode in each of E fresh (unstaggered) envs; `act` maps the actor observation
// (obs_dim x E) to actions (1 x E). Returns the mean episode return.
template <typename Act>
double EpisodeReturn(const mjModel* model, int obs_dim, uint64_t seed, Act act) {
  PendulumEnvs envs(model, kNumEnvs, seed, /*stagger=*/false);
  Eigen::MatrixXf actor_obs(obs_dim, kNumEnvs), critic_obs(kCriticDim, kNumEnvs),
      actions(1, kNumEnvs);
  std::vector<double> finished;
  for (int t = 0; t < kEpisodeSteps; ++t) {
    envs.Observe(&actor_obs, &critic_obs);
    act(actor_obs, &actions);
    for (int e = 0; e < kNumEnvs; ++e) {
      uint8_t timeout = 0, diverged = 0;
      envs.Step(e, actions(0, e), &timeout, &diverged, &finished);
      EXPECT_FALSE(diverged);
    }
  }
  EXPECT_EQ(finished.size(), static_cast<size_t>(kNumEnvs));
  return Mean(finished);
}

TEST(PpoLearnsTest, PendulumSwingUp) {
  Eigen::setNbThreads(1);
  sim::InstallMujocoHandlers();
  StatusOr<sim::ModelPtr> model_or = sim::LoadModel(RGMT_PENDULUM_XML);
  ASSERT_TRUE(model_or.ok()) << model_or.status().ToString();
  const mjModel* model = model_or->get();
  ASSERT_EQ(model->nq, 1);
  ASSERT_EQ(model->nu, 1);
  ASSERT_EQ(model->actuator_ctrllimited[0], 1);

  LearnerOptions options;
  options.config = PendulumConfig();
  options.io = PendulumIo();
  options.critic_dim = kCriticDim;
  options.num_envs = kNumEnvs;
  options.num_acquisition_bins = 1;
  StatusOr<std::unique_ptr<PpoLearner>> learner_or = PpoLearner::Create(options);
  ASSERT_TRUE(learner_or.ok()) << learner_or.status().ToString();
  PpoLearner& learner = **learner_or;
  nn::Policy& policy = learner.policy();
  RolloutStorage& storage = learner.storage();
  const int T = storage.horizon();
  const int E = kNumEnvs;
  const int obs_dim = options.io.obs_dim();
  policy.ReserveInference(E);

  // Baselines, one episode per env from the same start states: uniform random torques in the
  // motor's range, and the untrained policy sampling as the collection does.
  Noise baseline_noise(kSeed ^ 0xBEEF);
  const double random_return = EpisodeReturn(model, obs_dim, kSeed ^ 0x5A5A,
                                             [&](const Eigen::MatrixXf&, Eigen::MatrixXf* a) {
                                               for (Eigen::Index e = 0; e < a->cols(); ++e)
                                                 (*a)(0, e) = baseline_noise.Uniform(-1, 1);
                                             });
  const double untrained_return = EpisodeReturn(
      model, obs_dim, kSeed ^ 0x5A5A, [&](const Eigen::MatrixXf& obs, Eigen::MatrixXf* a) {
        Eigen::MatrixXf mean(1, E), std_m(1, E);
        Eigen::VectorXf lp(E);
        SampleActions(policy, obs, &baseline_noise, &mean, a, &std_m, &lp);
      });
  std::printf("baselines (%d episodes each): random torque %.1f, untrained policy %.1f\n", E,
              random_return, untrained_return);

  PendulumEnvs envs(model, E, kSeed, /*stagger=*/true);
  Noise noise(kSeed * 0x9E3779B97F4A7C15ULL + 1);
  Eigen::MatrixXf actor_obs(obs_dim, E), critic_obs(kCriticDim, E), mean(1, E), actions(1, E),
      std_m(1, E);
  Eigen::VectorXf log_prob(E), value = Eigen::VectorXf::Zero(E), reward(E);
  std::vector<uint8_t> failure(E, 0), timeout(E, 0), diverged(E, 0), role(E, 0);
  std::vector<int32_t> clip(E, 0), bin(E, 0);
  std::vector<int64_t> version(E, 0);
  const std::vector<double> bin_probs{1.0};

  std::vector<double> episodes;     // every counted episode's return, in finishing order
  std::vector<size_t> episodes_at;  // episodes.size() after each update
  int64_t total_diverged = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int u = 0; u < kMaxUpdates; ++u) {
    storage.Clear();
    for (int t = 0; t < T; ++t) {
      envs.Observe(&actor_obs, &critic_obs);
      SampleActions(policy, actor_obs, &noise, &mean, &actions, &std_m, &log_prob);
      for (int e = 0; e < E; ++e) {
        const double cost = envs.Step(e, actions(0, e), &timeout[e], &diverged[e], &episodes);
        reward[e] = static_cast<float>(-cost * kRewardScale);
        total_diverged += diverged[e];
        version[e] = learner.version();
      }
      storage.Add(t, StepBatch{.actor_obs = actor_obs,
                               .critic_obs = critic_obs,
                               .actions = actions,
                               .action_mean = mean,
                               .action_std = std_m,
                               .log_prob = log_prob,
                               .value = value,
                               .reward = reward,
                               .failure = failure,
                               .timeout = timeout,
                               .diverged = diverged,
                               .role = role,
                               .clip = clip,
                               .bin = bin,
                               .policy_version = version});
    }
    envs.Observe(&actor_obs, &critic_obs);
    const UpdateStats st = learner.Update(critic_obs, bin_probs);
    const size_t before = episodes_at.empty() ? 0 : episodes_at.back();
    episodes_at.push_back(episodes.size());
    const std::vector<double> now(episodes.begin() + static_cast<std::ptrdiff_t>(before),
                                  episodes.end());
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf(
        "update %3d  %5.1fs  episodes %2zu  return %8.1f  last-%d %8.1f  std %.3f  lr %.2g  "
        "kl %.4f  ev %.2f  vloss %.3f\n",
        u + 1, secs, now.size(), now.empty() ? NAN : Mean(now), E,
        episodes.size() < static_cast<size_t>(E)
            ? NAN
            : Mean(std::vector<double>(episodes.end() - E, episodes.end())),
        st.action_std, st.learning_rate, st.kl, st.explained_variance, st.value_loss);
    std::fflush(stdout);
  }
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const size_t from = episodes_at[kMaxUpdates - kLastUpdates - 1];
  const std::vector<double> window(episodes.begin() + static_cast<std::ptrdiff_t>(from),
                                   episodes.end());
  const double trained = Mean(window);
  std::printf(
      "random %.1f, untrained %.1f, trained (last %d updates, %zu episodes) %.1f; "
      "threshold %.1f; %d updates in %.1f s\n",
      random_return, untrained_return, kLastUpdates, window.size(), trained, kReturnThreshold,
      kMaxUpdates, secs);
  EXPECT_EQ(total_diverged, 0);
  ASSERT_GE(window.size(), static_cast<size_t>(E));
  EXPECT_GE(trained, kReturnThreshold);
  EXPECT_GE(trained, random_return + kMinMargin);
  EXPECT_GE(trained, untrained_return + kMinMargin);
  // The threshold must be out of a random policy's reach for the test to mean anything.
  EXPECT_LT(random_return, kReturnThreshold - kMinMargin);
  EXPECT_LT(untrained_return, kReturnThreshold - kMinMargin);
#if defined(NDEBUG) && !defined(RGMT_SANITIZE)
  // The budget, wall clock, for optimised builds (about 10 s on an idle core); not
  // under the sanitizers, which make it several times slower (214 s beside ctest -j2).
  EXPECT_LT(secs, kMaxSeconds);
#endif
}

}  // namespace
}  // namespace rgmt::learner
