// Learner update throughput: rollout samples consumed per second by PpoLearner::Update
// (5 epochs x 4 mini-batches of PPO + value loss + Adam) for the paper-size and the small
// network, on synthetic rollouts of the tracking observation sizes, with the achieved
// GFLOP/s of the network math printed beside it (compare nn_bench's same-run GEMM roofline).
//   build/bench/learner_bench [--envs 64] [--config deploy/configs/small.textproto]
#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

#include "common/config/config.h"
#include "common/env/layout.h"
#include "common/util/flags.h"
#include "learner/ppo_learner.h"

int main(int argc, char** argv) {
  using namespace rgmt;
  int64_t envs = 64, updates = 2;
  std::string config_path;
  std::vector<std::string> sets;
  FlagParser flags("learner_bench [--envs N] [--config FILE] [--set ...]", "PpoLearner::Update samples/s.");
  flags.AddInt("envs", &envs, "envs in the rollout (x horizon = samples per update)");
  flags.AddInt("updates", &updates, "updates to time (after one warm-up)");
  flags.AddString("config", &config_path, "run config (default: the paper's)");
  flags.AddRepeated("set", &sets, "override a config field");
  if (Status s = flags.Parse({argv + 1, argv + argc}); !s.ok() || flags.help_requested()) {
    std::cerr << (s.ok() ? flags.Help() : s.message() + "\n");
    return s.ok() ? 0 : 2;
  }
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << cfg.status().message() << "\n";
    return 2;
  }
  env::ObsLayout layout;
  learner::LearnerOptions o;
  o.config = *cfg;
  o.io.history_length = layout.history;
  o.io.ref_tokens = layout.tokens();
  o.critic_dim = layout.critic_dim();
  o.num_envs = static_cast<int>(envs);
  auto l = learner::PpoLearner::Create(o).value();
  const int T = cfg->ppo().horizon(), E = static_cast<int>(envs), A = env::kActionDim;
  std::mt19937_64 rng(1);
  std::normal_distribution<float> n(0, 1);
  auto fill = [&] {
    learner::RolloutStorage& s = l->storage();
    s.Clear();
    Eigen::MatrixXf obs(o.io.obs_dim(), E), crit(o.critic_dim, E), act(A, E), mean(A, E), stdm = Eigen::MatrixXf::Ones(A, E);
    Eigen::VectorXf logp(E), rew(E), zero = Eigen::VectorXf::Zero(E);
    std::vector<uint8_t> flags0(E, 0);
    std::vector<int32_t> ids(E, 0);
    std::vector<int64_t> ver(E, l->version());
    for (int t = 0; t < T; ++t) {
      for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = n(rng);
      for (Eigen::Index i = 0; i < crit.size(); ++i) crit.data()[i] = n(rng);
      for (Eigen::Index i = 0; i < act.size(); ++i) act.data()[i] = n(rng);
      mean.setZero();
      logp.setConstant(-0.5f * A * 2.8379f);
      for (int e = 0; e < E; ++e) rew[e] = n(rng);
      s.Add(t, {obs, crit, act, mean, stdm, logp, zero, rew, flags0, flags0, flags0, flags0, ids, ids, ver});
    }
  };
  Eigen::MatrixXf last = Eigen::MatrixXf::Random(o.critic_dim, E);
  const std::vector<double> probs = {1.0};
  fill();
  l->Update(last, probs);
  double secs = 0;
  for (int64_t u = 0; u < updates; ++u) {
    fill();
    const auto t0 = std::chrono::steady_clock::now();
    l->Update(last, probs);
    secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double samples = static_cast<double>(E) * T * updates;
  const double passes = samples * cfg->ppo().num_epochs();
  const double gflop = passes * (l->policy().TrainMacsPerSample() + l->critic().TrainMacsPerSample()) * 2e-9;
  std::printf("actor %lld params, critic %lld params; %d envs x %d steps, %d epochs x %d mini-batches\n",
              (long long)l->policy().num_params(), (long long)l->critic().num_params(), E, T, cfg->ppo().num_epochs(),
              cfg->ppo().num_mini_batches());
  std::printf("update: %.0f rollout samples/s (%.0f sample-epochs/s, %.1f GFLOP/s network math), %.2f s per update\n",
              samples / secs, passes / secs, gflop / secs, secs / updates);
  return 0;
}
