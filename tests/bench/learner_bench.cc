// Learner update throughput: rollout samples consumed per second by PpoLearner::Update
// (5 epochs x 4 mini-batches of PPO + value loss + Adam) for the paper-size and the small
// network, on synthetic rollouts of the tracking observation sizes, with the achieved
// GFLOP/s of the network math beside the same-run GEMM roofline (nn::MatMul of the dominant
// layer's shape on one thread, times the threads in use).
//   build/bench/learner_bench [--envs 64] [--config FILE] [--set ...] [--threads T] [--updates 2]
//   mpirun -n K build/bench/learner_bench ...  (rank 0 times, the others follow; see
//                                                learner/learner_ranks.h)
// Other modes:
//   --balance K   the mini-batch of --envs as K gradient slots on one thread: each slot's
//                 forward+backward time (min / mean / max): is the per-slot work balanced?
//   --reduce      (under mpirun) the ranks' ordered slot sum at the actor's + critic's
//                 parameter count: ms per mini-batch step and per update
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <random>
#include <vector>

#include "common/config/config.h"
#include "common/env/layout.h"
#include "common/nn/gemm.h"
#include "common/util/flags.h"
#include "learner/learner_ranks.h"
#include "learner/ppo_learner.h"

namespace {

using namespace rgmt;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// GFLOP/s of nn::MatMul, 1024 x 1024 times 1024 x n, one thread, at the learner's precision:
// the roofline per thread.
double MatMulGflops(Eigen::Index n, nn::GemmPrecision precision) {
  const nn::GemmPrecisionScope scope(precision);
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(1024, 1024),
                        x = Eigen::MatrixXf::Random(1024, n);
  Eigen::MatrixXf c(1024, n);
  nn::MatMul<float>(a, false, x, false, c, false);
  double best = 1e30;
  for (int r = 0; r < 5; ++r) {
    const auto t0 = Clock::now();
    nn::MatMul<float>(a, false, x, false, c, false);
    best = std::min(best, Seconds(t0));
  }
  return 2.0 * 1024 * 1024 * static_cast<double>(n) / best * 1e-9;
}

void FillRollout(learner::PpoLearner* l, const learner::LearnerOptions& o, std::mt19937_64* rng) {
  learner::RolloutStorage& s = l->storage();
  const int T = s.horizon(), E = s.num_envs(), A = o.io.action_dim;
  std::normal_distribution<float> n(0, 1);
  s.Clear();
  Eigen::MatrixXf obs(o.io.obs_dim(), E), crit(o.critic_dim, E), act(A, E), mean(A, E),
      stdm = Eigen::MatrixXf::Ones(A, E);
  Eigen::VectorXf logp(E), rew(E), zero = Eigen::VectorXf::Zero(E);
  std::vector<uint8_t> flags0(E, 0);
  std::vector<int32_t> ids(E, 0);
  std::vector<int64_t> ver(E, l->version());
  for (int t = 0; t < T; ++t) {
    for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = n(*rng);
    for (Eigen::Index i = 0; i < crit.size(); ++i) crit.data()[i] = n(*rng);
    for (Eigen::Index i = 0; i < act.size(); ++i) act.data()[i] = n(*rng);
    mean.setZero();
    logp.setConstant(-0.5f * A * 2.8379f);
    for (int e = 0; e < E; ++e) rew[e] = n(*rng);
    s.Add(t, {obs, crit, act, mean, stdm, logp, zero, rew, flags0, flags0, flags0, flags0, ids, ids,
              ver});
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::unique_ptr<learner::LearnerRanks> ranks;
  if (learner::LearnerRanks::Launched()) {
    auto r = learner::LearnerRanks::Init(&argc, &argv);
    if (!r.ok()) {
      std::cerr << r.status().message() << "\n";
      return 2;
    }
    ranks = std::move(*r);
  }
  int64_t envs = 64, updates = 2, threads = -1, balance = 0;
  bool reduce = false;
  std::string config_path;
  std::vector<std::string> sets;
  FlagParser flags(
      "learner_bench [--envs N] [--config FILE] [--set ...] [--threads T] [--balance K] [--reduce]",
      "PpoLearner::Update samples/s (under mpirun: over the ranks).");
  flags.AddInt("envs", &envs, "envs in the rollout (x horizon = samples per update)");
  flags.AddInt("updates", &updates, "updates to time (after one warm-up)");
  flags.AddInt("threads", &threads, "learner threads (default: the config's runtime.threads)");
  flags.AddInt("balance", &balance, "time the mini-batch as K slots on one thread instead");
  flags.AddBool("reduce", &reduce, "under mpirun: time the ranks' slot sum instead");
  flags.AddString("config", &config_path, "run config (default: the paper's)");
  flags.AddRepeated("set", &sets, "override a config field");
  if (Status s = flags.Parse({argv + 1, argv + argc}); !s.ok() || flags.help_requested()) {
    if (!ranks || ranks->rank() == 0) std::cerr << (s.ok() ? flags.Help() : s.message() + "\n");
    return s.ok() ? 0 : 2;
  }

  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << cfg.status().message() << "\n";
    return 2;
  }
  if (threads >= 0) cfg->mutable_runtime()->set_threads(static_cast<int>(threads));
  env::ObsLayout layout;
  learner::LearnerOptions o;
  o.config = *cfg;
  o.io.history_length = layout.history;
  o.io.ref_tokens = layout.tokens();
  o.critic_dim = layout.critic_dim();
  o.num_envs = static_cast<int>(envs);
  const int T = cfg->ppo().horizon(), E = static_cast<int>(envs);
  const int K = cfg->ppo().num_mini_batches();
  const Eigen::Index minibatch = static_cast<Eigen::Index>(E) * T / K;
  const int nthreads = nn::ResolveThreads({.threads = cfg->runtime().threads()});

  if (reduce) {
    // The slot sum of one mini-batch step: every rank holds one slot of each network.
    if (!ranks) {
      std::cerr << "learner_bench --reduce: run it under mpirun -n K\n";
      return 2;
    }
    auto l = learner::PpoLearner::Create(o).value();
    const Eigen::Index n = l->policy().num_params() + l->critic().num_params();
    std::vector<nn::VecX<float>> slots(static_cast<size_t>(ranks->size()));
    slots[static_cast<size_t>(ranks->rank())] = nn::VecX<float>::Ones(n);
    nn::VecX<float> out = nn::VecX<float>::Zero(n);
    const int reps = 10;
    ranks->ReduceSlots(&slots, ranks->rank(), ranks->rank() + 1, out);  // warm-up
    double best = 1e30;
    for (int r = 0; r < reps; ++r) {
      slots[static_cast<size_t>(ranks->rank())].setOnes();
      out.setZero();
      const auto t0 = Clock::now();
      ranks->ReduceSlots(&slots, ranks->rank(), ranks->rank() + 1, out);
      best = std::min(best, Seconds(t0));
    }
    if (ranks->rank() == 0) {
      const int steps = cfg->ppo().num_epochs() * K;
      std::printf(
          "reduce: %lld floats (actor + critic) over %d ranks: %.1f ms per mini-batch step, %.2f s "
          "per update "
          "(%d steps), %.2f GB/s through each rank\n",
          static_cast<long long>(n), ranks->size(), best * 1e3, best * steps, steps,
          2.0 * static_cast<double>(n) * sizeof(float) / best * 1e-9);
    }
    return out[0] == static_cast<float>(ranks->size()) ? 0 : 1;
  }

  if (ranks && ranks->rank() > 0) {
    const Status s = ranks->Follow();
    if (!s.ok()) std::cerr << s.message() << "\n";
    return s.ok() ? 0 : 1;
  }
  o.group = ranks && ranks->size() > 1 ? ranks.get() : nullptr;
  auto l = learner::PpoLearner::Create(o).value();

  if (balance > 0) {
    // K slots of the mini-batch, each timed alone on one thread (in chunks of
    // learner_chunk_size, as in an update).
    nn::ParallelOptions p;
    p.threads = 1;
    p.chunk_size = cfg->runtime().learner_chunk_size();
    p.slots = 1;
    p.precision = nn::LearnerPrecisionOf(cfg->runtime());
    const Eigen::MatrixXf obs = Eigen::MatrixXf::Random(o.io.obs_dim(), minibatch);
    nn::Policy::Workspace ws;
    Eigen::VectorXf grads = Eigen::VectorXf::Zero(l->policy().num_params());
    auto loss = [](Eigen::Index, const nn::MatIn<float>& mean, const nn::VecIn<float>&,
                   nn::MatOut<float> dmean, nn::VecOut<float>) -> double {
      dmean = mean * 1e-3f;
      return 0.0;
    };
    std::vector<double> t(static_cast<size_t>(balance));
    // One warm-up (buffers, caches), then every slot once, as an update runs them.
    l->policy().ForwardBackward(obs.middleCols(0, minibatch / balance), loss, grads, p, &ws);
    for (int64_t s = 0; s < balance; ++s) {
      const Eigen::Index b = s * minibatch / balance, e = (s + 1) * minibatch / balance;
      const Eigen::MatrixXf part = obs.middleCols(b, e - b);
      const auto t0 = Clock::now();
      l->policy().ForwardBackward(part, loss, grads, p, &ws);
      t[static_cast<size_t>(s)] = Seconds(t0);
    }
    double sum = 0;
    for (double v : t) sum += v;
    const double mean = sum / static_cast<double>(balance);
    const auto [mn, mx] = std::minmax_element(t.begin(), t.end());
    std::printf(
        "balance: %lld samples as %lld slots (%lld-%lld samples each), one thread: per-slot ms min "
        "%.1f mean %.1f "
        "max %.1f, max/mean %.3f, sum %.2f s\n",
        static_cast<long long>(minibatch), static_cast<long long>(balance),
        static_cast<long long>(minibatch / balance),
        static_cast<long long>((minibatch + balance - 1) / balance), *mn * 1e3, mean * 1e3,
        *mx * 1e3, *mx / mean, sum);
    return 0;
  }

  if (o.group != nullptr) ranks->SendInit(o, *l);
  std::mt19937_64 rng(1);
  Eigen::MatrixXf last = Eigen::MatrixXf::Random(o.critic_dim, E);
  const std::vector<double> probs = {1.0};
  learner::UpdateStats parts;
  auto one_update = [&] {
    FillRollout(l.get(), o, &rng);
    const auto t0 = Clock::now();
    if (o.group != nullptr) ranks->SendUpdate(*l, last, probs);
    const double bcast = Seconds(t0);
    parts = l->Update(last, probs);
    parts.seconds_prepare += bcast;  // the broadcast of the rollout counts as preparation
    return Seconds(t0);
  };
  one_update();
  double secs = 0;
  double prep = 0, gather = 0, fwbw = 0, opt = 0, norm = 0;
  for (int64_t u = 0; u < updates; ++u) {
    secs += one_update();
    prep += parts.seconds_prepare;
    gather += parts.seconds_gather;
    fwbw += parts.seconds_forward_backward;
    opt += parts.seconds_optimizer;
    norm += parts.seconds_normalization;
  }
  if (ranks) ranks->SendStop();
  const double samples = static_cast<double>(E) * T * updates;
  const double passes = samples * cfg->ppo().num_epochs();
  const double gflop =
      passes * (l->policy().TrainMacsPerSample() + l->critic().TrainMacsPerSample()) * 2e-9;
  const int nranks = ranks ? ranks->size() : 1;
  const double roof =
      MatMulGflops(cfg->runtime().learner_chunk_size(), nn::LearnerPrecisionOf(cfg->runtime())) *
      nthreads * nranks;
  const nn::ParallelOptions mb = nn::ForBatch({.chunk_size = cfg->runtime().learner_chunk_size(),
                                               .slots = cfg->runtime().learner_max_slots()},
                                              minibatch);
  std::printf(
      "actor %lld params, critic %lld params; %d envs x %d steps, %d epochs x %d mini-batches of "
      "%lld "
      "(%d slots); %d rank(s) x %d thread(s); products on %s%s\n",
      (long long)l->policy().num_params(), (long long)l->critic().num_params(), E, T,
      cfg->ppo().num_epochs(), K, static_cast<long long>(minibatch), mb.slots, nranks, nthreads,
      nn::GemmDescription().c_str(),
      cfg->runtime().learner_precision() == config::BF16 ? " (BF16)" : "");
  std::printf(
      "update: %.0f rollout samples/s (%.0f sample-epochs/s, %.1f GFLOP/s network math), %.2f s "
      "per update\n",
      samples / secs, passes / secs, gflop / secs, secs / updates);
  auto pct = [&](double v) { return 100.0 * v / secs; };
  std::printf(
      "time: forward+backward %.0f%% (%.1f GFLOP/s while in it), gather %.1f%%, optimizer %.1f%%, "
      "prepare (values, GAE, STAR, pi_ref%s) %.1f%%, input statistics %.1f%%\n",
      pct(fwbw), gflop / std::max(1e-9, fwbw), pct(gather), pct(opt), o.group ? ", broadcast" : "",
      pct(prep), pct(norm));
  std::printf(
      "roofline: nn::MatMul 1024x1024x%d %.1f GFLOP/s per thread x %d = %.1f GFLOP/s; network math "
      "at %.0f%% of it\n",
      cfg->runtime().learner_chunk_size(), roof / (nthreads * nranks), nthreads * nranks, roof,
      100.0 * gflop / secs / roof);
  return 0;
}
