// Throughput of the paper-size actor (and critic) on this CPU, beside a plain Eigen GEMM of
// the dominant layer's shape (1024 x 1024 times 1024 x N) measured in the same run.
//   build/bench/nn_bench [--threads N] [--minibatch 24576] [--critic_input 1728] [--seconds 1]
// Forward: the inference path (ForwardInference, one thread) at batch 1, 64 and 4096, and
// ForwardParallel at 64 and 4096 on all threads. Forward + backward: ForwardBackward over the
// learner's mini-batch (4096 envs * 24 steps / 4 mini-batches = 24576 samples) on one thread
// and on all threads. GFLOP/s count the matrix products (2 flops per multiply-add); each
// figure is the best of several timed repetitions.
// GCC 12 takes Eigen's AVX-512 intrinsics (_mm512_undefined_ps) for uninitialized reads
// under -march=native (RGMT_NATIVE).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "common/nn/critic.h"
#include "common/nn/gemm.h"
#include "common/nn/policy.h"
#include "common/util/flags.h"

namespace rgmt::nn {
namespace {

using Eigen::MatrixXf;
using Eigen::VectorXf;
using Clock = std::chrono::steady_clock;

// Best seconds per call of fn over repetitions filling about `seconds` (at least 2 calls).
double BestSeconds(const std::function<void()>& fn, double seconds) {
  fn();  // warm-up (buffers, scratch, caches)
  double best = 1e30, total = 0;
  int reps = 0;
  while (reps < 2 || (total < seconds && reps < 1000)) {
    const auto t0 = Clock::now();
    fn();
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    best = std::min(best, dt);
    total += dt;
    ++reps;
  }
  return best;
}

// GFLOP/s of C = A * X with A 1024 x 1024 and X 1024 x n through Eigen's own product on
// `threads` threads.
double EigenGemmGflops(Index n, int threads, double seconds) {
  Eigen::setNbThreads(threads);
  const MatrixXf a = MatrixXf::Random(1024, 1024), x = MatrixXf::Random(1024, n);
  MatrixXf c(1024, n);
  const double t = BestSeconds([&] { c.noalias() = a * x; }, seconds);
  Eigen::setNbThreads(1);
  return 2.0 * 1024 * 1024 * n / t * 1e-9;
}

// GFLOP/s of the same product through nn::MatMul (Eigen's kernel, single-threaded).
double MatMulGflops(Index n, double seconds) {
  const MatrixXf a = MatrixXf::Random(1024, 1024), x = MatrixXf::Random(1024, n);
  MatrixXf c(1024, n);
  const double t = BestSeconds([&] { MatMul<float>(a, false, x, false, c, false); }, seconds);
  return 2.0 * 1024 * 1024 * n / t * 1e-9;
}

void Row(const char* what, Index batch, int threads, double samples_per_s, double flops,
         double gemm_gflops) {
  const double gflops = samples_per_s * flops * 1e-9;
  std::printf("%-34s %7ld %3d %12.0f %9.1f %12.1f %6.0f%%\n", what, static_cast<long>(batch),
              threads, samples_per_s, gflops, gemm_gflops, 100.0 * gflops / gemm_gflops);
}

struct Options {
  int threads = 1;  // the all-cores rows
  Index minibatch = 24576;
  Index critic_input = 1728;
  Index chunk = 512;
  double seconds = 1.0;
};

// Parses the flags; returns false (after printing) when the program should exit with *code.
bool ParseOptions(int argc, char** argv, Options* options, int* code) {
  int64_t threads = 0, minibatch = options->minibatch, critic_input = options->critic_input,
          chunk = options->chunk;
  FlagParser flags("nn_bench", "Throughput of the paper-size policy network.");
  flags.AddInt("threads", &threads, "threads for the all-cores rows (0 = all)");
  flags.AddInt("minibatch", &minibatch, "samples of the forward+backward rows");
  flags.AddInt("critic_input", &critic_input, "privileged observation size of the critic");
  flags.AddInt("chunk", &chunk, "ParallelOptions::chunk_size of the parallel rows");
  flags.AddDouble("seconds", &options->seconds, "time per measurement (best repetition)");
  const Status status = flags.Parse(std::vector<std::string>(argv + 1, argv + argc));
  if (!status.ok() || flags.help_requested()) {
    std::fprintf(status.ok() ? stdout : stderr, "%s\n",
                 status.ok() ? flags.Help().c_str() : status.ToString().c_str());
    *code = status.ok() ? 0 : 2;
    return false;
  }
#ifdef _OPENMP
  options->threads = threads > 0 ? static_cast<int>(threads) : omp_get_max_threads();
#else
  options->threads = 1;
#endif
  options->minibatch = minibatch;
  options->critic_input = critic_input;
  options->chunk = chunk;
  return true;
}

void BenchForward(Policy& policy, const MatrixXf& obs, const Options& o) {
  const double flops = 2 * policy.ForwardMacsPerSample();
  policy.ReserveInference(4096);
  MatrixXf mean(policy.action_dim(), 4096);
  for (Index batch : {Index(1), Index(64), Index(4096)}) {
    const double t = BestSeconds(
        [&] { policy.ForwardInference(obs.leftCols(batch), mean.leftCols(batch)); }, o.seconds);
    Row("actor forward (inference)", batch, 1, batch / t, flops,
        EigenGemmGflops(batch, 1, o.seconds));
  }
  // All cores: the batch split into one chunk per thread at least (inference-sized chunks).
  Policy::Workspace ws;
  for (Index batch : {Index(64), Index(4096)}) {
    ParallelOptions options;
    options.threads = o.threads;
    options.chunk_size = std::min(Policy::kInferenceChunk, (batch + o.threads - 1) / o.threads);
    const double t = BestSeconds(
        [&] { policy.ForwardParallel(obs.leftCols(batch), mean.leftCols(batch), options, &ws); },
        o.seconds);
    Row("actor forward (parallel)", batch, o.threads, batch / t, flops,
        EigenGemmGflops(batch, o.threads, o.seconds));
  }
}

void BenchTrain(const Policy& policy, const MatrixXf& obs, const Options& o) {
  // A cheap loss whose gradient reaches every parameter: 0.5 ||mean||^2 / B.
  const double inv_b = 1.0 / o.minibatch;
  const Policy::LossFn loss = [inv_b](Index, const MatIn<float>& m, const VecIn<float>&,
                                      MatOut<float> dm, VecOut<float> dls) {
    dm += static_cast<float>(inv_b) * m;
    dls.array() += static_cast<float>(inv_b * m.cols());
    return 0.5 * inv_b * m.squaredNorm();
  };
  VectorXf grads = VectorXf::Zero(policy.num_params());
  Policy::Workspace ws;
  ParallelOptions options;
  options.chunk_size = o.chunk;
  for (int threads : {1, o.threads}) {
    options.threads = threads;
    const double t =
        BestSeconds([&] { policy.ForwardBackward(obs, loss, grads, options, &ws); }, o.seconds);
    Row("actor forward+backward", o.minibatch, threads, o.minibatch / t,
        2 * policy.TrainMacsPerSample(), EigenGemmGflops(o.minibatch, threads, o.seconds));
    if (o.threads == 1) break;
  }
}

void BenchCritic(const Critic& critic, const Options& o) {
  const MatrixXf obs = MatrixXf::Random(o.critic_input, o.minibatch);
  const double inv_b = 1.0 / o.minibatch;
  const Critic::LossFn loss = [inv_b](Index, const VecIn<float>& v, VecOut<float> dv) {
    dv += static_cast<float>(inv_b) * v;
    return 0.5 * inv_b * v.squaredNorm();
  };
  VectorXf grads = VectorXf::Zero(critic.num_params());
  Critic::Workspace ws;
  ParallelOptions options;
  options.chunk_size = o.chunk;
  for (int threads : {1, o.threads}) {
    options.threads = threads;
    const double t =
        BestSeconds([&] { critic.ForwardBackward(obs, loss, grads, options, &ws); }, o.seconds);
    Row("critic forward+backward", o.minibatch, threads, o.minibatch / t,
        2 * critic.TrainMacsPerSample(), EigenGemmGflops(o.minibatch, threads, o.seconds));
    if (o.threads == 1) break;
  }
}

int Run(int argc, char** argv) {
  Options o;
  int code = 0;
  if (!ParseOptions(argc, argv, &o, &code)) return code;
  Eigen::setNbThreads(1);
  auto created = Policy::Create(config::PolicyConfig(), PolicyIo(), 1);
  if (!created.ok()) {
    std::fprintf(stderr, "%s\n", created.status().ToString().c_str());
    return 1;
  }
  Policy& policy = **created;
  const Critic critic(policy.config(), o.critic_input, 2);
  std::printf("nn_bench: Eigen %d.%d.%d, SIMD %s, %d threads\n", EIGEN_WORLD_VERSION,
              EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, Eigen::SimdInstructionSetsInUse(),
              o.threads);
  std::printf("actor: %ld parameters, obs %ld, %.2f MFLOP/sample forward, %.2f forward+backward\n",
              static_cast<long>(policy.num_params()), static_cast<long>(policy.obs_dim()),
              2e-6 * policy.ForwardMacsPerSample(), 2e-6 * policy.TrainMacsPerSample());
  std::printf("critic: %ld parameters (input %ld), %.2f MFLOP/sample forward+backward\n",
              static_cast<long>(critic.num_params()), static_cast<long>(o.critic_input),
              2e-6 * critic.TrainMacsPerSample());
  std::printf("\n%-34s %7s %3s %12s %9s %12s %7s\n", "", "batch", "thr", "samples/s", "GFLOP/s",
              "GEMM GFLOP/s", "of GEMM");
  const MatrixXf obs = MatrixXf::Random(policy.obs_dim(), std::max<Index>(o.minibatch, 4096));
  BenchForward(policy, obs, o);
  BenchTrain(policy, obs.leftCols(o.minibatch), o);
  BenchCritic(critic, o);
  std::printf("\nnn::MatMul 1024x1024x%ld (a chunk's GEMM, one thread): %.1f GFLOP/s\n",
              static_cast<long>(o.chunk), MatMulGflops(o.chunk, o.seconds));
  return 0;
}

}  // namespace
}  // namespace rgmt::nn

int main(int argc, char** argv) { return rgmt::nn::Run(argc, argv); }
