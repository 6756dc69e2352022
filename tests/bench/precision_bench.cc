// BF16 against FP32 on a real batch (runtime.learner_precision): the config's G1 env steps E
// envs for T steps with actions sampled from the policy (a checkpoint's, or a fresh one of the
// config's size), then the actor's gradient of the batch's negative log-likelihood and the
// critic's of 0.5 (v - r)^2 are taken at FP32 and at BF16 on the same batch. Prints each
// gradient's relative L2 error and cosine against FP32, and forward + backward samples/s at
// both precisions on one thread and on all threads.
//   build/bench/precision_bench [--config FILE] [--checkpoint FILE] [--envs 64] [--steps 24]
//                               [--chunk 384] [--set ...]
#include <Eigen/Core>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "actor/rollout_worker.h"
#include "common/env/layout.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/nn/critic.h"
#include "common/nn/gemm.h"
#include "common/nn/network_io.h"
#include "common/nn/policy.h"
#include "common/util/flags.h"
#include "tests/bench/env_setup.h"

namespace rgmt {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Index;
using Eigen::MatrixXf;
using Eigen::VectorXf;

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// E x T transitions of the real env with actions ~ N(mean, std) of `policy`: an actor's
// horizon (RolloutWorker::Collect).
actor::Trajectory Collect(const config::RunConfig& cfg,
                          std::shared_ptr<const motion::MotionLibrary> library,
                          const nn::Policy& policy, int envs, int steps) {
  actor::WorkerOptions wo;
  wo.env.env = cfg.env();
  wo.env.sampling = cfg.sampling();
  wo.env.num_envs = envs;
  wo.env.seed = cfg.seed();
  wo.horizon = steps;
  const std::vector<motion::ClipRef> clips = motion::AllClips(*library);
  auto worker = actor::RolloutWorker::Create(wo, library, clips, {}, policy).value();
  actor::Trajectory t;
  worker->Collect(&t);
  return t;
}

struct Grads {
  VectorXf actor, critic;
};

Grads Gradients(const nn::Policy& policy, const nn::Critic& critic, const actor::Trajectory& b,
                nn::ParallelOptions options) {
  const Index n = b.actor_obs.cols();
  const float inv_n = 1.0f / static_cast<float>(n);
  // -log N(a | mean, std) / n: dmean = (mean - a) / std^2 / n, dlog_std = (1 - z^2) / n.
  const nn::Policy::LossFn nll = [&](Index begin, const nn::MatIn<float>& mean,
                                     const nn::VecIn<float>& log_std, nn::MatOut<float> dmean,
                                     nn::VecOut<float> dlog_std) {
    double loss = 0;
    for (Index j = 0; j < mean.cols(); ++j) {
      for (Index i = 0; i < mean.rows(); ++i) {
        const float inv_var = std::exp(-2 * log_std(i));
        const float d = mean(i, j) - b.actions(i, begin + j);
        dmean(i, j) += d * inv_var * inv_n;
        dlog_std(i) += (1 - d * d * inv_var) * inv_n;
        loss += (0.5 * d * d * inv_var + log_std(i)) * inv_n;
      }
    }
    return loss;
  };
  const nn::Critic::LossFn mse = [&](Index begin, const nn::VecIn<float>& v, nn::VecOut<float> dv) {
    const VectorXf d = v - b.reward.segment(begin, v.size());
    dv += d * inv_n;
    return 0.5 * d.squaredNorm() * inv_n;
  };
  Grads g{VectorXf::Zero(policy.num_params()), VectorXf::Zero(critic.num_params())};
  nn::Policy::Workspace pws;
  nn::Critic::Workspace cws;
  policy.ForwardBackward(b.actor_obs, nll, g.actor, options, &pws);
  critic.ForwardBackward(b.critic_obs, mse, g.critic, options, &cws);
  return g;
}

void Compare(const char* what, const VectorXf& fp32, const VectorXf& bf16) {
  const double rel = (bf16 - fp32).norm() / std::max(1e-30f, fp32.norm());
  const double cosine = fp32.dot(bf16) / std::max(1e-30f, fp32.norm() * bf16.norm());
  std::printf("%s gradient: relative L2 error %.2e, cosine %.6f (%lld parameters)\n", what, rel,
              cosine, static_cast<long long>(fp32.size()));
}

int Run(int argc, char** argv) {
  int64_t envs = 64, steps = 24, chunk = 384;
  std::string config_path, checkpoint;
  std::vector<std::string> sets;
  FlagParser flags(
      "precision_bench [--config FILE] [--checkpoint FILE] [--envs N] [--steps T] [--chunk C]",
      "BF16 against FP32 gradients on a real batch, and their forward+backward rates.");
  flags.AddString("config", &config_path, "run config (default: the paper's)");
  flags.AddString("checkpoint", &checkpoint,
                  "policy weights (default: a fresh policy of the config)");
  flags.AddInt("envs", &envs, "envs of the batch");
  flags.AddInt("steps", &steps, "steps per env (batch = envs x steps)");
  flags.AddInt("chunk", &chunk, "ParallelOptions::chunk_size (the learner's learner_chunk_size)");
  flags.AddRepeated("set", &sets, "override a config field");
  if (Status s = flags.Parse({argv + 1, argv + argc}); !s.ok() || flags.help_requested()) {
    std::cerr << (s.ok() ? flags.Help() : s.message() + "\n");
    return s.ok() ? 0 : 2;
  }
  const bench::EnvSetup setup = bench::LoadEnvSetup(sets, config_path);
  if (setup.exit_code != 0) return setup.exit_code;
  const config::RunConfig& cfg = setup.config;
  if (Status s = nn::GemmPrecisionStatus(nn::GemmPrecision::kBf16); !s.ok()) {
    std::cerr << "precision_bench: " << s.message() << "\n";
    return 2;
  }
  std::unique_ptr<nn::Policy> policy;
  if (checkpoint.empty()) {
    const env::ObsLayout layout{cfg.env().observation().history_length(),
                                cfg.env().observation().ref_half_window()};
    nn::PolicyIo io;
    io.history_length = layout.history;
    io.ref_tokens = layout.tokens();
    auto created = nn::Policy::Create(cfg.policy(), io, cfg.seed());
    if (!created.ok()) {
      std::cerr << "precision_bench: " << created.status().message() << "\n";
      return 2;
    }
    policy = std::move(created).value();
  } else {
    auto loaded = nn::LoadPolicy(checkpoint);
    if (!loaded.ok()) {
      std::cerr << "precision_bench: " << loaded.status().message() << "\n";
      return 2;
    }
    policy = std::move(loaded).value();
  }
  const actor::Trajectory b =
      Collect(cfg, setup.library, *policy, static_cast<int>(envs), static_cast<int>(steps));
  const nn::Critic critic(policy->config(), b.critic_obs.rows(), cfg.seed() + 1);
  std::printf(
      "precision_bench: actor %lld, critic %lld parameters; batch %lld (%lld envs x %lld steps) of "
      "the G1 "
      "env, policy %s; products on %s\n",
      (long long)policy->num_params(), (long long)critic.num_params(),
      (long long)b.actor_obs.cols(), (long long)envs, (long long)steps,
      checkpoint.empty() ? "fresh" : checkpoint.c_str(), nn::GemmDescription().c_str());
  nn::ParallelOptions options;
  options.chunk_size = chunk;
  options.slots = static_cast<int>((b.actor_obs.cols() + chunk - 1) / chunk);
  options.threads = 1;
  const Grads fp32 = Gradients(*policy, critic, b, options);
  options.precision = nn::GemmPrecision::kBf16;
  const Grads bf16 = Gradients(*policy, critic, b, options);
  Compare("actor ", fp32.actor, bf16.actor);
  Compare("critic", fp32.critic, bf16.critic);
#ifdef _OPENMP
  const int all = omp_get_max_threads();
#else
  const int all = 1;
#endif
  for (int threads : {1, all}) {
    options.threads = threads;
    double rate[2];
    for (int p = 0; p < 2; ++p) {
      options.precision = p == 0 ? nn::GemmPrecision::kFp32 : nn::GemmPrecision::kBf16;
      Gradients(*policy, critic, b, options);  // warm-up: primitives, workspaces
      double best = 1e30;
      for (int r = 0; r < 3; ++r) {
        const Clock::time_point t0 = Clock::now();
        Gradients(*policy, critic, b, options);
        best = std::min(best, Seconds(t0));
      }
      rate[p] = static_cast<double>(b.actor_obs.cols()) / best;
    }
    std::printf(
        "forward+backward (actor + critic), %d thread(s): FP32 %.0f samples/s, BF16 %.0f "
        "samples/s: x%.2f\n",
        threads, rate[0], rate[1], rate[1] / rate[0]);
    if (all == 1) break;
  }
  return 0;
}

}  // namespace
}  // namespace rgmt

int main(int argc, char** argv) { return rgmt::Run(argc, argv); }
