// nn::MatMul<float> on both backends: values against a double reference, the bits'
// independence of the calling thread, and the run-time dispatch to the CPU's instructions.
// Registered twice: as is, and with ONEDNN_MAX_CPU_ISA=AVX2 (an AVX2-only node).
#include <gtest/gtest.h>
#include <omp.h>

#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "common/nn/gemm.h"
#include "common/nn/gemm_onednn.h"
#include "common/nn/parallel.h"
#include "common/nn/policy.h"
#include "tests/common/nn/test_configs.h"

namespace rgmt::nn {
namespace {

using Eigen::MatrixXd;
using Eigen::MatrixXf;

class BackendScope {
 public:
  explicit BackendScope(GemmBackend b) : saved_(CurrentGemmBackend()) { SetGemmBackend(b); }
  ~BackendScope() { SetGemmBackend(saved_); }

 private:
  GemmBackend saved_;
};

// op(x) in double: x^T when `transpose`.
MatrixXd Op(const MatrixXd& x, bool transpose) { return transpose ? MatrixXd(x.transpose()) : x; }

double RelativeError(const MatrixXf& got, const MatrixXd& want) {
  return (got.cast<double>() - want).cwiseAbs().maxCoeff() / want.cwiseAbs().maxCoeff();
}

TEST(GemmTest, BothBackendsMatchADoubleProductForEveryTransposeAndAccumulate) {
  const Index shapes[][3] = {{2, 2, 1},     {5, 3, 40},     {128, 96, 64},   {32, 16, 38},
                             {29, 400, 64}, {300, 70, 200}, {1024, 96, 384}, {64, 128, 96}};
  for (GemmBackend backend : {GemmBackend::kOneDnn, GemmBackend::kEigen}) {
    BackendScope scope(backend);
    for (const auto& s : shapes) {
      const Index m = s[0], n = s[1], k = s[2];
      for (int ta = 0; ta < 2; ++ta) {
        for (int tb = 0; tb < 2; ++tb) {
          const MatrixXf a = ta ? MatrixXf::Random(k, m) : MatrixXf::Random(m, k);
          const MatrixXf b = tb ? MatrixXf::Random(n, k) : MatrixXf::Random(k, n);
          const MatrixXd opa = Op(a.cast<double>(), ta), opb = Op(b.cast<double>(), tb);
          const MatrixXf c0 = MatrixXf::Random(m, n);
          const std::string where = GemmDescription() + " " + std::to_string(m) + "x" +
                                    std::to_string(n) + "x" + std::to_string(k) + " ta " +
                                    std::to_string(ta) + " tb " + std::to_string(tb);
          MatrixXf c = c0;
          MatMul<float>(a, ta, b, tb, c, /*accumulate=*/false);
          EXPECT_LT(RelativeError(c, opa * opb), 1e-5) << where;
          c = c0;
          MatMul<float>(a, ta, b, tb, c, /*accumulate=*/true);
          EXPECT_LT(RelativeError(c, c0.cast<double>() + opa * opb), 1e-5) << where;
        }
      }
    }
  }
}

TEST(GemmTest, OneDnnReadsAndWritesBlocksWithOuterStrides) {
  BackendScope scope(GemmBackend::kOneDnn);
  const MatrixXf big_a = MatrixXf::Random(90, 80), big_b = MatrixXf::Random(70, 60);
  MatrixXf big_c = MatrixXf::Zero(100, 100);
  MatMul<float>(big_a.block(3, 2, 50, 40), false, big_b.block(1, 4, 40, 55), false,
                big_c.block(5, 6, 50, 55), false);
  const MatrixXd want =
      big_a.block(3, 2, 50, 40).cast<double>() * big_b.block(1, 4, 40, 55).cast<double>();
  EXPECT_LT(RelativeError(big_c.block(5, 6, 50, 55), want), 1e-5);
  // Nothing outside the block is written.
  MatrixXf outside = big_c;
  outside.block(5, 6, 50, 55).setZero();
  EXPECT_EQ(outside.cwiseAbs().maxCoeff(), 0);
}

// The training pass of the paper's policy (every layer's forward, dW and dx products, blocks
// of the parameter vector, the dx rows of a slice) agrees across the backends in float.
TEST(GemmTest, BothBackendsGiveThePolicysTrainingPassWithinFloatError) {
  const PolicyIo io;
  const Policy policy(testing::PaperConfig(), io, 3);
  const Index batch = 96;
  const MatrixXf obs = testing::RandomObs(io, batch, 8).cast<float>();
  const MatrixXf target = MatrixXf::Random(io.action_dim, batch);
  const Policy::LossFn loss = [&](Index begin, const MatIn<float>& mean, const VecIn<float>&,
                                  MatOut<float> dmean, VecOut<float> dlog_std) {
    const MatrixXf d = mean - target.middleCols(begin, mean.cols());
    dmean += d / batch;
    dlog_std.array() += 1.0f / batch;
    return 0.5 * d.squaredNorm() / batch;
  };
  ParallelOptions options;
  options.chunk_size = 32;
  options.slots = 3;
  Eigen::VectorXf grads[2];
  double losses[2];
  for (int b = 0; b < 2; ++b) {
    BackendScope scope(b == 0 ? GemmBackend::kEigen : GemmBackend::kOneDnn);
    Policy::Workspace ws;
    grads[b] = Eigen::VectorXf::Zero(policy.num_params());
    losses[b] = policy.ForwardBackward(obs, loss, grads[b], options, &ws);
  }
  EXPECT_NEAR(losses[1], losses[0], 1e-5 * std::abs(losses[0]));
  const double rel = (grads[1] - grads[0]).norm() / grads[0].norm();
  EXPECT_LT(rel, 1e-4);
  EXPECT_GT(grads[0].cwiseAbs().maxCoeff(), 0);
}

// oneDNN sizes its OpenMP team from the caller's thread count; MatMul runs each product on
// the calling thread alone (and restores the count), so the bits are the same from any
// context: one thread, four, or inside a parallel region.
TEST(GemmTest, OneDnnBitsDoNotDependOnTheCallersThreadCount) {
  BackendScope scope(GemmBackend::kOneDnn);
  const MatrixXf a = MatrixXf::Random(1024, 512), b = MatrixXf::Random(512, 384);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  MatrixXf one(1024, 384);
  MatMul<float>(a, false, b, false, one, false);
  omp_set_num_threads(4);
  MatrixXf four(1024, 384);
  MatMul<float>(a, false, b, false, four, false);
  EXPECT_EQ(omp_get_max_threads(), 4) << "MatMul must restore the caller's thread count";
  MatrixXf inside(1024, 384);
#pragma omp parallel num_threads(2)
  {
    if (omp_get_thread_num() == 1) MatMul<float>(a, false, b, false, inside, false);
  }
  omp_set_num_threads(saved);
  EXPECT_EQ(std::memcmp(one.data(), four.data(), sizeof(float) * one.size()), 0);
  EXPECT_EQ(std::memcmp(one.data(), inside.data(), sizeof(float) * one.size()), 0);
}

// The dispatch picks the widest instructions the CPU (and ONEDNN_MAX_CPU_ISA) allows.
TEST(GemmTest, OneDnnDispatchesToTheInstructionsTheCpuHas) {
  BackendScope scope(GemmBackend::kOneDnn);
  const std::string description = GemmDescription();
  const char* cap = std::getenv("ONEDNN_MAX_CPU_ISA");
  __builtin_cpu_init();
  const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
  if (cap != nullptr && std::string(cap) == "AVX2") {
    EXPECT_EQ(description, "onednn avx2");
  } else if (avx512) {
    EXPECT_EQ(description.rfind("onednn avx512_core", 0), 0u) << description;
  } else if (__builtin_cpu_supports("avx2")) {
    EXPECT_EQ(description.rfind("onednn avx2", 0), 0u) << description;
  }
  BackendScope eigen(GemmBackend::kEigen);
  EXPECT_EQ(GemmDescription().rfind("eigen ", 0), 0u) << GemmDescription();
}

// oneDNN here dispatches below AVX-512 (an AVX2 CPU, or ONEDNN_MAX_CPU_ISA=AVX2): no BF16.
bool OnAnAvx2OnlyNode() { return onednn::IsaName().rfind("avx512", 0) != 0; }

TEST(Bf16Test, RoundsToNearestEvenAndKeepsNanAndInfinity) {
  EXPECT_EQ(onednn::ToBf16(1.0f), 0x3f80);
  EXPECT_EQ(onednn::ToBf16(-2.0f), 0xc000);
  // 1 + 2^-8 lies halfway between 1 (0x3f80, even) and 1 + 2^-7 (0x3f81): to 0x3f80.
  EXPECT_EQ(onednn::ToBf16(1.00390625f), 0x3f80);
  // 1 + 3 * 2^-8 lies halfway between 0x3f81 and 0x3f82 (even): to 0x3f82.
  EXPECT_EQ(onednn::ToBf16(1.01171875f), 0x3f82);
  // Just above halfway rounds up.
  EXPECT_EQ(onednn::ToBf16(1.0040f), 0x3f81);
  EXPECT_EQ(onednn::ToBf16(std::numeric_limits<float>::infinity()), 0x7f80);
  const uint16_t nan = onednn::ToBf16(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(nan & 0x7f80, 0x7f80);
  EXPECT_NE(nan & 0x007f, 0);
  // The largest float rounds past the largest bfloat16: infinity.
  EXPECT_EQ(onednn::ToBf16(std::numeric_limits<float>::max()), 0x7f80);
}

// The vector conversion (AVX512-BF16 where the CPU has it) gives ToBf16's bits, on the
// values where rounding rules differ: ties, NaN, infinities, denormals, signed zeros.
TEST(Bf16Test, TheVectorConversionIsTheScalarOne) {
  std::vector<float> x = {1.00390625f,
                          1.01171875f,
                          -1.00390625f,
                          0.0f,
                          -0.0f,
                          std::numeric_limits<float>::denorm_min(),
                          -1e-40f,
                          1e-39f,
                          std::numeric_limits<float>::min(),
                          std::numeric_limits<float>::max(),
                          std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::quiet_NaN(),
                          -std::numeric_limits<float>::quiet_NaN()};
  std::mt19937 rng(5);
  std::uniform_int_distribution<uint32_t> bits;
  while (x.size() < 1000) {
    const uint32_t u = bits(rng);
    float f;
    std::memcpy(&f, &u, sizeof(f));
    x.push_back(f);
  }
  std::vector<uint16_t> out(x.size());
  onednn::ToBf16(x.data(), static_cast<Index>(x.size()), out.data());
  for (size_t i = 0; i < x.size(); ++i) {
    uint32_t u;
    std::memcpy(&u, &x[i], sizeof(u));
    ASSERT_EQ(out[i], onednn::ToBf16(x[i])) << "value " << i << " bits " << std::hex << u;
  }
  EXPECT_EQ(onednn::ToBf16(std::numeric_limits<float>::denorm_min()), 0x0000);
  EXPECT_EQ(onednn::ToBf16(-1e-40f), 0x8000);
}

double Bf16Round(float x) {
  const uint32_t u = static_cast<uint32_t>(onednn::ToBf16(x)) << 16;
  float f;
  std::memcpy(&f, &u, sizeof(f));
  return f;
}

// BF16 products are exact products of the rounded inputs summed in FP32: within FP32 sum error
// of the double product of the rounded inputs, and visibly off the FP32 product.
TEST(Bf16Test, ProductsAreTheRoundedInputsSummedInFp32) {
  BackendScope scope(GemmBackend::kOneDnn);
  if (OnAnAvx2OnlyNode()) {
    const Status s = GemmPrecisionStatus(GemmPrecision::kBf16);
    EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(s.message().find("avx2"), std::string::npos) << s.message();
    return;
  }
  ASSERT_TRUE(GemmPrecisionStatus(GemmPrecision::kBf16).ok())
      << GemmPrecisionStatus(GemmPrecision::kBf16).message();
  const Index shapes[][3] = {{5, 3, 40}, {128, 96, 64}, {300, 70, 200}, {1024, 96, 384}};
  for (const auto& s : shapes) {
    const Index m = s[0], n = s[1], k = s[2];
    for (int ta = 0; ta < 2; ++ta) {
      for (int tb = 0; tb < 2; ++tb) {
        const MatrixXf a = ta ? MatrixXf::Random(k, m) : MatrixXf::Random(m, k);
        const MatrixXf b = tb ? MatrixXf::Random(n, k) : MatrixXf::Random(k, n);
        const MatrixXd ra = a.unaryExpr([](float x) { return Bf16Round(x); }).cast<double>();
        const MatrixXd rb = b.unaryExpr([](float x) { return Bf16Round(x); }).cast<double>();
        const MatrixXd want = Op(ra, ta) * Op(rb, tb);
        const MatrixXd fp32 = Op(a.cast<double>(), ta) * Op(b.cast<double>(), tb);
        const std::string where = std::to_string(m) + "x" + std::to_string(n) + "x" +
                                  std::to_string(k) + " ta " + std::to_string(ta) + " tb " +
                                  std::to_string(tb);
        const MatrixXf c0 = MatrixXf::Random(m, n);
        MatrixXf c = c0, d = c0;
        {
          const GemmPrecisionScope bf16(GemmPrecision::kBf16);
          MatMul<float>(a, ta, b, tb, c, /*accumulate=*/false);
          MatMul<float>(a, ta, b, tb, d, /*accumulate=*/true);
        }
        EXPECT_LT(RelativeError(c, want), 2e-6) << where;
        EXPECT_GT(RelativeError(c, fp32), 1e-4) << where;
        EXPECT_LT(RelativeError(d, c0.cast<double>() + want), 2e-6) << where;
      }
    }
  }
}

TEST(Bf16Test, PrecisionBelongsToTheThreadAndParallelOptionsSetItPerChunk) {
  BackendScope scope(GemmBackend::kOneDnn);
  EXPECT_EQ(CurrentGemmPrecision(), GemmPrecision::kFp32);
  ParallelOptions options;
  options.chunk_size = 1;
  options.threads = 2;
  options.precision = GemmPrecision::kBf16;
  std::vector<int> seen(8, -1);
  ForEachChunk(8, options, [&](int, Index begin, Index) {
    seen[static_cast<size_t>(begin)] = CurrentGemmPrecision() == GemmPrecision::kBf16;
  });
  EXPECT_EQ(seen, std::vector<int>(8, 1));
  options.slots = 4;
  ForEachSlotChunk(8, options, [&](int, int, Index begin, Index) {
    seen[static_cast<size_t>(begin)] = CurrentGemmPrecision() == GemmPrecision::kBf16 ? 2 : 0;
  });
  EXPECT_EQ(seen, std::vector<int>(8, 2));
  // The caller's thread (and OpenMP's pool after the loop) are back at FP32.
  EXPECT_EQ(CurrentGemmPrecision(), GemmPrecision::kFp32);
  options.precision = GemmPrecision::kFp32;
  ForEachChunk(8, options, [&](int, Index begin, Index) {
    seen[static_cast<size_t>(begin)] = CurrentGemmPrecision() == GemmPrecision::kBf16;
  });
  EXPECT_EQ(seen, std::vector<int>(8, 0));
}

// ConstantWeightsScope: a weight block is rounded once per scope and reused (the bits of
// rounding it every time); a block outside the range is not kept; a new scope sees new values.
TEST(Bf16Test, ConstantWeightsAreRoundedOncePerScopeWithTheSameBits) {
  BackendScope scope(GemmBackend::kOneDnn);
  if (OnAnAvx2OnlyNode()) {  // no BF16 products there (ProductsAreTheRoundedInputs...)
    EXPECT_FALSE(GemmPrecisionStatus(GemmPrecision::kBf16).ok());
    return;
  }
  const GemmPrecisionScope bf16(GemmPrecision::kBf16);
  Eigen::VectorXf params = Eigen::VectorXf::Random(64 * 48 + 100);
  const MatrixXf x = MatrixXf::Random(48, 40), dy = MatrixXf::Random(64, 40);
  auto w = [&]() { return Eigen::Map<const MatrixXf>(params.data() + 100, 64, 48); };
  MatrixXf want_y(64, 40), want_dx(48, 40);
  MatMul<float>(w(), false, x, false, want_y, false);
  MatMul<float>(w(), true, dy, false, want_dx, false);
  const int64_t hits = onednn::ConstantRangeHits();
  MatrixXf y(64, 40), dx(48, 40);
  {
    const ConstantWeightsScope constant(params.data(), params.size());
    MatMul<float>(w(), false, x, false, y, false);
    MatMul<float>(w(), true, dy, false, dx, false);  // the same block, the other orientation
    EXPECT_EQ(onednn::ConstantRangeHits(), hits + 1);
    EXPECT_EQ(y, want_y);
    EXPECT_EQ(dx, want_dx);
    // A block that runs past the range's end is rounded every time.
    const ConstantWeightsScope inner(params.data(), params.size() - 1);
    MatMul<float>(w(), false, x, false, y, false);
    MatMul<float>(w(), false, x, false, y, false);
    EXPECT_EQ(onednn::ConstantRangeHits(), hits + 1);
  }
  params.tail(64 * 48).setRandom();  // the next step's weights, at the same address
  MatrixXf next(64, 40);
  MatMul<float>(w(), false, x, false, want_y, false);
  {
    const ConstantWeightsScope constant(params.data(), params.size());
    MatMul<float>(w(), false, x, false, next, false);
  }
  EXPECT_EQ(next, want_y);
}

// The networks' parallel paths hold their parameters constant: a BF16 training pass gives the
// same bits twice, and after the parameters change in place, those of a fresh copy.
TEST(Bf16Test, APolicysBf16PassAfterItsParametersChangeIsAFreshCopysPass) {
  BackendScope scope(GemmBackend::kOneDnn);
  if (OnAnAvx2OnlyNode()) {  // no BF16 products there (ProductsAreTheRoundedInputs...)
    EXPECT_FALSE(GemmPrecisionStatus(GemmPrecision::kBf16).ok());
    return;
  }
  const PolicyIo io = testing::SmallIo();
  Policy policy(testing::SmallConfig(), io, 3);
  const Index batch = 64;
  const MatrixXf obs = testing::RandomObs(io, batch, 8).cast<float>();
  const Policy::LossFn loss = [&](Index, const MatIn<float>& mean, const VecIn<float>&,
                                  MatOut<float> dmean, VecOut<float>) {
    dmean += mean / batch;
    return 0.5 * mean.squaredNorm() / batch;
  };
  ParallelOptions options;
  options.chunk_size = 16;
  options.slots = 2;
  options.threads = 2;
  options.precision = GemmPrecision::kBf16;
  auto pass = [&](const Policy& p) {
    Policy::Workspace ws;
    Eigen::VectorXf g = Eigen::VectorXf::Zero(p.num_params());
    p.ForwardBackward(obs, loss, g, options, &ws);
    return g;
  };
  const Eigen::VectorXf first = pass(policy);
  EXPECT_EQ(pass(policy), first);
  policy.params() += 0.01f * Eigen::VectorXf::Random(policy.num_params());
  const Eigen::VectorXf changed = pass(policy);
  const Policy copy = policy;
  EXPECT_NE(changed, first);
  EXPECT_EQ(changed, pass(copy));
  EXPECT_GT(onednn::ConstantRangeHits(), 0);  // the calling thread reused rounded weights
}

TEST(Bf16Test, TheEigenBackendRefusesBf16) {
  BackendScope scope(GemmBackend::kEigen);
  const Status s = GemmPrecisionStatus(GemmPrecision::kBf16);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("oneDNN"), std::string::npos) << s.message();
  EXPECT_TRUE(GemmPrecisionStatus(GemmPrecision::kFp32).ok());
}

}  // namespace
}  // namespace rgmt::nn
