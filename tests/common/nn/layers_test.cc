// Gradient checks and values of the elementary layers, in double, batch 1 and 5.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/nn/activation.h"
#include "common/nn/fsq.h"
#include "common/nn/gemm.h"
#include "common/nn/layer_norm.h"
#include "common/nn/linear.h"
#include "common/nn/mlp.h"
#include "common/nn/params.h"
#include "common/nn/positional_embedding.h"
#include "tests/common/nn/gradcheck.h"

namespace rgmt::nn {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using testing::CheckLayer;
using testing::LayerGrads;
using testing::RandomAwayFromZero;
using testing::RandomMatrix;

constexpr Index kBatches[] = {1, 5};

TEST(MatMulTest, MatchesEigenForAllTransposesAndShapes) {
  const Index shapes[][3] = {{1, 1, 1},   {3, 4, 2},     {7, 1, 9},      {1, 8, 5},
                             {64, 5, 64}, {128, 33, 29}, {200, 70, 300}, {50, 600, 40}};
  for (const auto& s : shapes) {
    const Index m = s[0], n = s[1], k = s[2];
    for (int ta = 0; ta < 2; ++ta) {
      for (int tb = 0; tb < 2; ++tb) {
        const MatrixXd a = ta ? RandomMatrix(k, m, 1) : RandomMatrix(m, k, 1);
        const MatrixXd b = tb ? RandomMatrix(n, k, 2) : RandomMatrix(k, n, 2);
        const MatrixXd opa = ta ? MatrixXd(a.transpose()) : a;
        const MatrixXd opb = tb ? MatrixXd(b.transpose()) : b;
        const MatrixXd c0 = RandomMatrix(m, n, 3);
        MatrixXd c = c0;
        MatMul<double>(a, ta, b, tb, c, /*accumulate=*/false);
        EXPECT_LT((c - opa * opb).cwiseAbs().maxCoeff(), 1e-10) << m << "x" << n << "x" << k;
        c = c0;
        MatMul<double>(a, ta, b, tb, c, /*accumulate=*/true);
        EXPECT_LT((c - c0 - opa * opb).cwiseAbs().maxCoeff(), 1e-10) << m << "x" << n << "x" << k;
      }
    }
  }
}

TEST(MatMulTest, WorksOnBlocksWithOuterStrides) {
  const MatrixXd big_a = RandomMatrix(90, 80, 4), big_b = RandomMatrix(70, 60, 5);
  MatrixXd big_c = MatrixXd::Zero(100, 100);
  MatMul<double>(big_a.block(3, 2, 50, 40), false, big_b.block(1, 4, 40, 55), false,
                 big_c.block(5, 6, 50, 55), false);
  const MatrixXd want = big_a.block(3, 2, 50, 40) * big_b.block(1, 4, 40, 55);
  EXPECT_LT((big_c.block(5, 6, 50, 55) - want).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_EQ(big_c.block(0, 0, 5, 100).cwiseAbs().maxCoeff(), 0);
}

TEST(LinearTest, ForwardIsAffine) {
  ParamLayout layout;
  Linear<double> lin(3, 2, &layout, "l");
  ASSERT_EQ(layout.size(), 8);
  EXPECT_EQ(layout.tensors()[0].name, "l.weight");
  EXPECT_EQ(layout.tensors()[1].name, "l.bias");
  VectorXd p(8);
  p << 1, 2, 3, 4, 5, 6, 0.5, -0.5;  // W = [[1, 3, 5], [2, 4, 6]] column-major
  MatrixXd x(3, 1);
  x << 1, 1, 1;
  MatrixXd y(2, 1);
  lin.Forward(p, x, y);
  EXPECT_DOUBLE_EQ(y(0), 9.5);
  EXPECT_DOUBLE_EQ(y(1), 11.5);
}

TEST(LinearTest, InitIsPyTorchUniformAndSeeded) {
  ParamLayout layout;
  Linear<double> lin(16, 8, &layout, "l");
  VectorXd a(layout.size()), b(layout.size()), c(layout.size());
  InitRng r1(7), r2(7), r3(8);
  lin.Init(a, &r1);
  lin.Init(b, &r2);
  lin.Init(c, &r3);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_LE(a.cwiseAbs().maxCoeff(), 0.25);  // 1 / sqrt(16)
  EXPECT_GT(a.cwiseAbs().maxCoeff(), 0.2);
}

TEST(LinearTest, Gradcheck) {
  for (Index batch : kBatches) {
    ParamLayout layout;
    Linear<double> lin(4, 3, &layout, "l");
    VectorXd p(layout.size());
    InitRng rng(1);
    lin.Init(p, &rng);
    auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
      MatrixXd y(3, x.cols());
      lin.Forward(q, x, y);
      return y;
    };
    auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
      LayerGrads g{MatrixXd(4, x.cols()), VectorXd::Zero(q.size())};
      lin.Backward(q, x, dy, g.dx, g.dp);
      return g;
    };
    EXPECT_TRUE(CheckLayer(RandomMatrix(4, batch, 2), p, fwd, bwd)) << "batch " << batch;
  }
}

TEST(LinearTest, InputGradientOfARowSlice) {
  ParamLayout layout;
  Linear<double> lin(6, 3, &layout, "l");
  VectorXd p(layout.size());
  InitRng rng(3);
  lin.Init(p, &rng);
  const MatrixXd x = RandomMatrix(6, 5, 4), dy = RandomMatrix(3, 5, 5);
  MatrixXd full(6, 5), slice(2, 5);
  VectorXd g = VectorXd::Zero(p.size());
  lin.Backward(p, x, dy, full, g);
  lin.Backward(p, x, dy, slice, g, /*dx_row=*/3);
  EXPECT_LT((slice - full.middleRows(3, 2)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ActivationTest, Values) {
  MatrixXd x(1, 3);
  x << -1, 0.5, 2;
  MatrixXd y(1, 3);
  Activation<double>(config::ELU).Forward(x, y);
  EXPECT_NEAR(y(0), std::exp(-1.0) - 1, 1e-15);
  EXPECT_EQ(y(1), 0.5);
  Activation<double>(config::RELU).Forward(x, y);
  EXPECT_EQ(y(0), 0);
  Activation<double>(config::TANH).Forward(x, y);
  EXPECT_NEAR(y(2), std::tanh(2.0), 1e-15);
  Activation<double>(config::GELU).Forward(x, y);
  EXPECT_NEAR(y(2), 2 * 0.5 * (1 + std::erf(2 / std::sqrt(2.0))), 1e-15);
  Activation<double>(config::IDENTITY).Forward(x, y);
  EXPECT_EQ(y, x);
}

TEST(ActivationTest, GradcheckEveryKind) {
  for (config::Activation kind :
       {config::ELU, config::RELU, config::TANH, config::GELU, config::IDENTITY}) {
    const Activation<double> act(kind);
    for (Index batch : kBatches) {
      auto fwd = [&](const VectorXd&, const MatrixXd& x) {
        MatrixXd y(x.rows(), x.cols());
        act.Forward(x, y);
        return y;
      };
      auto bwd = [&](const VectorXd&, const MatrixXd& x, const MatrixXd& dy) {
        MatrixXd y(x.rows(), x.cols());
        act.Forward(x, y);
        LayerGrads g{MatrixXd(x.rows(), x.cols()), VectorXd()};
        act.Backward(x, y, dy, g.dx);
        return g;
      };
      EXPECT_TRUE(CheckLayer(RandomAwayFromZero(4, batch, 6), VectorXd(), fwd, bwd))
          << config::Activation_Name(kind) << " batch " << batch;
    }
  }
}

TEST(LayerNormTest, NormalisesEachColumn) {
  ParamLayout layout;
  LayerNorm<double> ln(6, &layout, "ln");
  VectorXd p(layout.size());
  ln.Init(p);
  const MatrixXd x = RandomMatrix(6, 3, 7, -5, 5);
  MatrixXd y(6, 3);
  LayerNorm<double>::Cache cache;
  ln.Forward(p, x, y, &cache);
  for (Index c = 0; c < 3; ++c) {
    EXPECT_NEAR(y.col(c).mean(), 0, 1e-12);
    EXPECT_NEAR(y.col(c).squaredNorm() / 6, 1, 1e-4);
  }
}

TEST(LayerNormTest, Gradcheck) {
  for (Index batch : kBatches) {
    ParamLayout layout;
    LayerNorm<double> ln(5, &layout, "ln");
    // Non-trivial gamma and beta.
    const VectorXd p = RandomMatrix(layout.size(), 1, 8, 0.5, 1.5).col(0);
    LayerNorm<double>::Cache cache;
    auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
      MatrixXd y(5, x.cols());
      ln.Forward(q, x, y, &cache);
      return y;
    };
    auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
      fwd(q, x);
      LayerGrads g{MatrixXd(5, x.cols()), VectorXd::Zero(q.size())};
      ln.Backward(q, dy, cache, g.dx, g.dp);
      return g;
    };
    EXPECT_TRUE(CheckLayer(RandomMatrix(5, batch, 9, -2, 2), p, fwd, bwd)) << "batch " << batch;
  }
}

TEST(MlpTest, GradcheckEveryActivation) {
  for (config::Activation kind : {config::ELU, config::TANH, config::GELU}) {
    for (Index batch : kBatches) {
      ParamLayout layout;
      Mlp<double> mlp({4, 6, 5, 3}, kind, &layout, "mlp");
      EXPECT_EQ(layout.tensors().size(), 6u);
      VectorXd p(layout.size());
      InitRng rng(10);
      mlp.Init(p, &rng);
      Mlp<double>::Cache cache;
      auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
        MatrixXd y(3, x.cols());
        mlp.Forward(q, x, y, &cache);
        return y;
      };
      auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
        fwd(q, x);
        LayerGrads g{MatrixXd(4, x.cols()), VectorXd::Zero(q.size())};
        mlp.Backward(q, x, dy, &cache, g.dx, g.dp);
        return g;
      };
      EXPECT_TRUE(CheckLayer(RandomMatrix(4, batch, 11, -2, 2), p, fwd, bwd))
          << config::Activation_Name(kind) << " batch " << batch;
    }
  }
}

TEST(MlpTest, SingleLayerAndSkippedInputGradient) {
  ParamLayout layout;
  Mlp<double> mlp({3, 2}, config::ELU, &layout, "mlp");
  VectorXd p(layout.size());
  InitRng rng(12);
  mlp.Init(p, &rng);
  Mlp<double>::Cache cache;
  auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
    MatrixXd y(2, x.cols());
    mlp.Forward(q, x, y, &cache);
    return y;
  };
  auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
    fwd(q, x);
    LayerGrads g{MatrixXd(), VectorXd::Zero(q.size())};
    mlp.Backward(q, x, dy, &cache, NoGrad<double>(), g.dp);
    return g;
  };
  EXPECT_TRUE(CheckLayer(RandomMatrix(3, 5, 13), p, fwd, bwd));
}

TEST(PositionalEmbeddingTest, Gradcheck) {
  for (Index batch : kBatches) {
    ParamLayout layout;
    PositionalEmbedding<double> pos(3, 4, &layout, "pos");
    VectorXd p(layout.size());
    InitRng rng(14);
    pos.Init(p, &rng);
    auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
      MatrixXd y(3, x.cols());
      pos.Forward(q, x, y);
      return y;
    };
    auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
      LayerGrads g{dy, VectorXd::Zero(q.size())};
      pos.Backward(dy, g.dp);
      return g;
    };
    EXPECT_TRUE(CheckLayer(RandomMatrix(3, 4 * batch, 15), p, fwd, bwd)) << "batch " << batch;
  }
}

TEST(FsqTest, OutputsLieOnTheGrid) {
  for (int levels : {2, 3, 5, 7, 8}) {
    const Fsq<double> fsq(levels);
    const MatrixXd z = RandomMatrix(8, 50, 16, -6, 6);
    MatrixXd y(8, 50);
    Fsq<double>::Cache cache;
    fsq.Forward(z, y, &cache);
    const double half_width = levels / 2;
    std::set<long> seen;
    for (Index i = 0; i < y.size(); ++i) {
      const double level = y.data()[i] * half_width;
      EXPECT_NEAR(level, std::round(level), 1e-12);
      EXPECT_LE(std::abs(y.data()[i]), 1.0 + 1e-12);
      seen.insert(std::lround(level));
    }
    EXPECT_EQ(static_cast<int>(seen.size()), levels) << "levels " << levels;
  }
  // Odd L: zero maps to zero, large inputs to +-1.
  MatrixXd z(3, 1), y(3, 1);
  z << 0, 50, -50;
  Fsq<double>::Cache cache;
  Fsq<double>(7).Forward(z, y, &cache);
  EXPECT_EQ(y(0), 0);
  EXPECT_EQ(y(1), 1);
  EXPECT_EQ(y(2), -1);
}

TEST(FsqTest, StraightThroughGradientIsTheSmoothBoundsGradient) {
  for (Index batch : kBatches) {
    // The rounded layer's backward equals the unrounded layer's (whose gradient is checked).
    const Fsq<double> rounded(7), smooth(7, /*round=*/false);
    auto fwd = [&](const VectorXd&, const MatrixXd& x) {
      MatrixXd y(x.rows(), x.cols());
      Fsq<double>::Cache cache;
      smooth.Forward(x, y, &cache);
      return y;
    };
    auto bwd = [&](const VectorXd&, const MatrixXd& x, const MatrixXd& dy) {
      MatrixXd y(x.rows(), x.cols());
      Fsq<double>::Cache c1, c2;
      smooth.Forward(x, y, &c1);
      rounded.Forward(x, y, &c2);
      LayerGrads g{MatrixXd(x.rows(), x.cols()), VectorXd()};
      MatrixXd g_rounded(x.rows(), x.cols());
      smooth.Backward(dy, c1, g.dx);
      rounded.Backward(dy, c2, g_rounded);
      EXPECT_EQ(g.dx, g_rounded);
      return g;
    };
    EXPECT_TRUE(CheckLayer(RandomMatrix(6, batch, 17, -2, 2), VectorXd(), fwd, bwd));
  }
}

}  // namespace
}  // namespace rgmt::nn
