// The hot paths allocate nothing: this binary links rgmt_nn_nomalloc (the nn sources built
// with EIGEN_RUNTIME_NO_MALLOC and assertions on, so any Eigen heap allocation aborts) and
// counts every operator new.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <thread>

#include "common/nn/critic.h"
#include "common/nn/gemm.h"
#include "common/nn/policy.h"
#include "tests/common/nn/test_configs.h"

namespace {
std::atomic<long> g_news{0};
}  // namespace

void* operator new(std::size_t n) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace rgmt::nn {
namespace {

using Eigen::MatrixXf;
using Eigen::VectorXf;
using testing::PaperConfig;
using testing::RandomObs;

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "this test must be built with EIGEN_RUNTIME_NO_MALLOC"
#endif

// The allocation-free contract is the Eigen backend's (oneDNN may allocate packing buffers).
class EigenBackend : public ::testing::Environment {
 public:
  void SetUp() override { SetGemmBackend(GemmBackend::kEigen); }
};
const ::testing::Environment* const kEigenBackend =
    ::testing::AddGlobalTestEnvironment(new EigenBackend);

// Forbids Eigen heap allocations and counts operator new while alive.
class NoAllocScope {
 public:
  NoAllocScope() : start_(g_news.load()) { Eigen::internal::set_is_malloc_allowed(false); }
  ~NoAllocScope() { Eigen::internal::set_is_malloc_allowed(true); }
  long news() const { return g_news.load() - start_; }

 private:
  long start_;
};

TEST(NoMallocTest, TheCheckIsLive) {
  EXPECT_DEATH(
      {
        NoAllocScope scope;
        Eigen::VectorXf v(100);
        v.setZero();
      },
      "heap allocation is forbidden");
}

// A fresh thread's scratch reserved for (rows, depth) covers every smaller product.
TEST(NoMallocTest, GemmScratchReserveCoversSmallerShapes) {
  std::thread([] {
    ThreadGemmScratch<float>().Reserve(1024, 1024);
    for (bool transpose : {false, true}) {
      for (Index m : {1024, 700, 64}) {
        for (Index k : {1024, 900, 400, 157, 29}) {
          for (Index n : {2, 64, 513, 3000}) {
            const MatrixXf a = transpose ? MatrixXf::Random(k, m) : MatrixXf::Random(m, k);
            const MatrixXf b = MatrixXf::Random(k, n);
            MatrixXf c(m, n);
            NoAllocScope scope;
            MatMul<float>(a, transpose, b, false, c, false);
            EXPECT_EQ(scope.news(), 0) << m << "x" << n << "x" << k;
          }
        }
      }
    }
  }).join();
}

TEST(NoMallocTest, InferenceAtPaperSize) {
  const PolicyIo io;
  Policy policy(PaperConfig(), io, 1);
  policy.ReserveInference(4096);
  const MatrixXf obs = RandomObs(io, 4096, 80).cast<float>();
  MatrixXf mean(29, 4096);
  for (Index batch : {1, 64, 4096, 7, 2}) {
    NoAllocScope scope;
    policy.ForwardInference(obs.leftCols(batch), mean.leftCols(batch));
    EXPECT_EQ(scope.news(), 0) << "batch " << batch;
  }
  EXPECT_TRUE(mean.allFinite());
}

TEST(NoMallocTest, UnifiedEncoderWithoutFsq) {
  const PolicyIo io;
  config::PolicyConfig c = PaperConfig();
  c.set_unified_encoder(true);
  c.set_use_fsq(false);
  Policy policy(c, io, 1);
  policy.ReserveInference(64);
  const MatrixXf obs = RandomObs(io, 64, 81).cast<float>();
  MatrixXf mean(29, 64);
  for (Index batch : {64, 1, 33}) {
    NoAllocScope scope;
    policy.ForwardInference(obs.leftCols(batch), mean.leftCols(batch));
    EXPECT_EQ(scope.news(), 0) << "batch " << batch;
  }
}

TEST(NoMallocTest, TrainingForwardBackward) {
  const PolicyIo io;
  const Policy policy(PaperConfig(), io, 2);
  const Critic critic(PaperConfig(), 300, 3);
  Policy::Cache cache;
  Critic::Cache critic_cache;
  const Index batch = 48;
  policy.ReserveTraining(batch, &cache);
  critic.ReserveTraining(batch, &critic_cache);
  const MatrixXf obs = RandomObs(io, batch, 82).cast<float>();
  const MatrixXf critic_obs = MatrixXf::Random(300, batch);
  MatrixXf mean(29, batch), value(1, batch);
  const MatrixXf dmean = MatrixXf::Random(29, batch), dvalue = MatrixXf::Random(1, batch);
  const VectorXf dlog_std = VectorXf::Random(29);
  VectorXf grads = VectorXf::Zero(policy.num_params());
  VectorXf critic_grads = VectorXf::Zero(critic.num_params());
  for (Index b : {batch, Index(17)}) {
    NoAllocScope scope;
    policy.Forward(obs.leftCols(b), &cache, mean.leftCols(b));
    policy.Backward(dmean.leftCols(b), dlog_std, &cache, grads);
    critic.Forward(critic_obs.leftCols(b), &critic_cache, value.leftCols(b));
    critic.Backward(dvalue.leftCols(b), &critic_cache, critic_grads);
    EXPECT_EQ(scope.news(), 0) << "batch " << b;
  }
  EXPECT_TRUE(grads.allFinite());
  EXPECT_GT(grads.cwiseAbs().maxCoeff(), 0);
}

}  // namespace
}  // namespace rgmt::nn
