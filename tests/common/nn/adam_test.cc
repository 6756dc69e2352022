#include "common/nn/adam.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/common/nn/gradcheck.h"

namespace rgmt::nn {
namespace {

using Eigen::VectorXd;
using Eigen::VectorXf;

TEST(AdamTest, MatchesTorchsUpdateRule) {
  const Index n = 40000;  // more than one parallel block
  AdamOptions options;
  options.learning_rate = 1e-2;
  Adam adam(n, options);
  VectorXf p = testing::RandomMatrix(n, 1, 70).col(0).cast<float>();
  VectorXd ref = p.cast<double>(), m = VectorXd::Zero(n), v = VectorXd::Zero(n);
  for (int t = 1; t <= 3; ++t) {
    const VectorXf g = testing::RandomMatrix(n, 1, 70 + t).col(0).cast<float>();
    adam.Step(p, g);
    const VectorXd gd = g.cast<double>();
    m = 0.9 * m + 0.1 * gd;
    v = 0.999 * v + 0.001 * gd.cwiseProduct(gd);
    const double bc1 = 1 - std::pow(0.9, t), bc2 = 1 - std::pow(0.999, t);
    ref.array() -= 1e-2 / bc1 * m.array() / (v.array().sqrt() / std::sqrt(bc2) + 1e-8);
  }
  EXPECT_EQ(adam.step(), 3);
  EXPECT_LT((p.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-5);
  adam.set_learning_rate(5e-4);
  EXPECT_EQ(adam.learning_rate(), 5e-4);
}

TEST(AdamTest, FirstStepMovesEveryParameterByTheLearningRate) {
  Adam adam(3, AdamOptions());
  VectorXf p = VectorXf::Zero(3), g(3);
  g << 2, -0.5, 1e-3;
  adam.Step(p, g);
  EXPECT_NEAR(p(0), -1e-3, 1e-8);
  EXPECT_NEAR(p(1), 1e-3, 1e-8);
  EXPECT_NEAR(p(2), -1e-3, 1e-7);
}

TEST(AdamTest, RestoreChecksSizes) {
  Adam adam(4, AdamOptions());
  EXPECT_TRUE(adam.Restore(VectorXf::Ones(4), VectorXf::Ones(4), 7).ok());
  EXPECT_EQ(adam.step(), 7);
  const Status s = adam.Restore(VectorXf::Ones(3), VectorXf::Ones(4), 7);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "Adam state has 3 / 4 entries, the optimizer 4");
}

TEST(ClipGradNormTest, ScalesOnlyAboveTheLimit) {
  VectorXf a(2), b(1);
  a << 3, 0;
  b << 4;
  EXPECT_NEAR(ClipGradNorm({a, b}, 10.0), 5.0, 1e-9);
  EXPECT_EQ(a(0), 3);
  EXPECT_NEAR(ClipGradNorm({a, b}, 1.0), 5.0, 1e-9);
  EXPECT_NEAR(a(0), 0.6, 1e-6);
  EXPECT_NEAR(b(0), 0.8, 1e-6);
  EXPECT_NEAR(GlobalNorm({a, b}), 1.0, 1e-6);
}

TEST(ClipGradNormTest, NormOfEveryLengthMatchesALongDoubleSum) {
  const VectorXf g = testing::RandomMatrix(2 * 16384 + 13, 1, 76).col(0).cast<float>();
  for (const Eigen::Index n :
       {Eigen::Index(1), Eigen::Index(7), Eigen::Index(8), Eigen::Index(16389), g.size()}) {
    VectorXf x = g.head(n);
    long double sum = 0;
    for (Eigen::Index i = 0; i < n; ++i) sum += static_cast<long double>(x[i]) * x[i];
    EXPECT_NEAR(GlobalNorm({x}), std::sqrt(static_cast<double>(sum)),
                1e-12 * std::sqrt(double(sum)))
        << "n " << n;
  }
}

TEST(ClipGradNormTest, NormIsThreadCountInvariant) {
  VectorXf g = testing::RandomMatrix(100000, 1, 75).col(0).cast<float>();
  EXPECT_EQ(GlobalNorm({g}, 1), GlobalNorm({g}, 2));
}

}  // namespace
}  // namespace rgmt::nn
