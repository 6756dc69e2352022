#include "common/nn/adam.h"

#include <algorithm>
#include <cmath>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace rgmt::nn {
namespace {

constexpr Index kBlock = 1 << 14;

int Threads(int threads) {
  if (threads > 0) return threads;
#ifdef _OPENMP
  return std::max(1, omp_get_max_threads());
#else
  return 1;
#endif
}

// The sum of x[i]^2 in double, in 8 interleaved partial sums added in a fixed order (so that
// it vectorises without -ffast-math and gives the same bits on every run of one build).
double SquaredNorm(const float* x, Index n) {
  constexpr Index kLanes = 8;
  double acc[kLanes] = {};
  Index i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (Index j = 0; j < kLanes; ++j) {
      const double v = x[i + j];
      acc[j] += v * v;
    }
  }
  for (Index j = 0; i < n; ++i, ++j) {
    const double v = x[i];
    acc[j] += v * v;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

}  // namespace

Adam::Adam(Index size, const AdamOptions& options)
    : options_(options), m_(Eigen::VectorXf::Zero(size)), v_(Eigen::VectorXf::Zero(size)) {}

void Adam::Step(VecOut<float> params, const VecIn<float>& grads) {
  RGMT_CHECK(params.size() == size() && grads.size() == size())
      << "Adam::Step: params " << params.size() << ", grads " << grads.size() << ", state "
      << size();
  ++step_;
  const double t = static_cast<double>(step_);
  const float b1 = static_cast<float>(options_.beta1);
  const float b2 = static_cast<float>(options_.beta2);
  const float step_size =
      static_cast<float>(options_.learning_rate / (1.0 - std::pow(options_.beta1, t)));
  const float inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(1.0 - std::pow(options_.beta2, t)));
  const float eps = static_cast<float>(options_.eps);
  const Index n = size();
  const Index blocks = (n + kBlock - 1) / kBlock;
  auto update = [&](Index blk) {
    const Index begin = blk * kBlock;
    const Index len = std::min(kBlock, n - begin);
    auto m = m_.segment(begin, len).array();
    auto v = v_.segment(begin, len).array();
    const auto g = grads.segment(begin, len).array();
    m = b1 * m + (1.0f - b1) * g;
    v = b2 * v + (1.0f - b2) * g.square();
    params.segment(begin, len).array() -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
  };
#ifdef _OPENMP
#pragma omp parallel for schedule(static) num_threads(Threads(options_.threads))
  for (Index blk = 0; blk < blocks; ++blk) update(blk);
#else
  for (Index blk = 0; blk < blocks; ++blk) update(blk);
#endif
}

Status Adam::Restore(const Eigen::VectorXf& m, const Eigen::VectorXf& v, int64_t step) {
  if (m.size() != size() || v.size() != size()) {
    return InvalidArgumentError("Adam state has " + std::to_string(m.size()) + " / " +
                                std::to_string(v.size()) + " entries, the optimizer " +
                                std::to_string(size()));
  }
  if (step < 0)
    return InvalidArgumentError("Adam step (" + std::to_string(step) + ") must be >= 0");
  m_ = m;
  v_ = v;
  step_ = step;
  return OkStatus();
}

double GlobalNorm(const std::vector<VecOut<float>>& grads, int threads) {
  double total = 0;
  for (const VecOut<float>& g : grads) {
    const Index n = g.size();
    const Index blocks = (n + kBlock - 1) / kBlock;
    std::vector<double> partial(blocks, 0.0);
    auto block_sum = [&](Index blk) {
      const Index begin = blk * kBlock;
      const Index len = std::min(kBlock, n - begin);
      partial[blk] = SquaredNorm(g.data() + begin, len);
    };
#ifdef _OPENMP
#pragma omp parallel for schedule(static) num_threads(Threads(threads))
    for (Index blk = 0; blk < blocks; ++blk) block_sum(blk);
#else
    for (Index blk = 0; blk < blocks; ++blk) block_sum(blk);
#endif
    for (double p : partial) total += p;
  }
  return std::sqrt(total);
}

double ClipGradNorm(const std::vector<VecOut<float>>& grads, double max_norm, int threads) {
  const double norm = GlobalNorm(grads, threads);
  const double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0) {
    for (VecOut<float> g : grads) g *= static_cast<float>(coef);
  }
  return norm;
}

}  // namespace rgmt::nn
