// Gradient checks of the attention layers, the transformer block and the history encoder,
// and the causal mask, in double, batch 1 and 5.
#include <gtest/gtest.h>

#include "common/nn/attention.h"
#include "common/nn/params.h"
#include "common/nn/transformer.h"
#include "tests/common/nn/gradcheck.h"

namespace rgmt::nn {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using testing::CheckLayer;
using testing::LayerGrads;
using testing::RandomMatrix;

constexpr Index kBatches[] = {1, 5};
constexpr Index kDim = 6;

// Checks MHA w.r.t. its queries, its keys/values and its parameters at once: the checked
// input is [xq | xkv] side by side.
void CheckAttention(bool causal, Index tq, Index tk, int heads) {
  for (Index batch : kBatches) {
    ParamLayout layout;
    MultiHeadAttention<double> mha(kDim, heads, causal, &layout, "mha");
    VectorXd p(layout.size());
    InitRng rng(20);
    mha.Init(p, &rng);
    MultiHeadAttention<double>::Cache cache;
    const Index nq = tq * batch, nk = tk * batch;
    auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
      MatrixXd y(kDim, nq);
      mha.Forward(q, x.leftCols(nq), x.rightCols(nk), tq, tk, y, &cache);
      return y;
    };
    auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
      fwd(q, x);
      LayerGrads g{MatrixXd(kDim, nq + nk), VectorXd::Zero(q.size())};
      MatrixXd dxq(kDim, nq), dxkv(kDim, nk);
      mha.Backward(q, x.leftCols(nq), x.rightCols(nk), dy, &cache, dxq, dxkv, g.dp);
      g.dx << dxq, dxkv;
      return g;
    };
    EXPECT_TRUE(CheckLayer(RandomMatrix(kDim, nq + nk, 21, -2, 2), p, fwd, bwd))
        << "causal " << causal << " tq " << tq << " tk " << tk << " batch " << batch;
  }
}

TEST(MultiHeadAttentionTest, GradcheckCausalSelfAttentionShapes) {
  CheckAttention(/*causal=*/true, 4, 4, 2);
  CheckAttention(/*causal=*/true, 1, 4, 3);
}

TEST(MultiHeadAttentionTest, GradcheckCrossAttention) {
  CheckAttention(/*causal=*/false, 1, 3, 2);
  CheckAttention(/*causal=*/false, 2, 5, 1);
}

TEST(MultiHeadAttentionTest, CausalMaskHidesLaterTokens) {
  ParamLayout layout;
  MultiHeadAttention<double> mha(kDim, 2, /*causal=*/true, &layout, "mha");
  VectorXd p(layout.size());
  InitRng rng(22);
  mha.Init(p, &rng);
  const Index t = 5;
  MatrixXd x = RandomMatrix(kDim, t, 23);
  MatrixXd y1(kDim, t), y2(kDim, t);
  MultiHeadAttention<double>::Cache cache;
  mha.Forward(p, x, x, t, t, y1, &cache);
  x.col(t - 1).setConstant(9);  // change the last token only
  mha.Forward(p, x, x, t, t, y2, &cache);
  EXPECT_LT((y1.leftCols(t - 1) - y2.leftCols(t - 1)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_GT((y1.col(t - 1) - y2.col(t - 1)).cwiseAbs().maxCoeff(), 1e-6);
  // Attention rows sum to one, masked entries are zero.
  const auto probs = cache.probs.View(t, t * 2);
  for (Index c = 0; c < probs.cols(); ++c) {
    EXPECT_NEAR(probs.col(c).sum(), 1, 1e-12);
    const Index i = c % t;
    if (i + 1 < t) {
      EXPECT_EQ(probs.col(c).tail(t - i - 1).cwiseAbs().maxCoeff(), 0);
    }
  }
}

TEST(MultiHeadAttentionTest, LastQueryEqualsTheFullSequencesLastOutput) {
  ParamLayout layout;
  MultiHeadAttention<double> mha(kDim, 3, /*causal=*/true, &layout, "mha");
  VectorXd p(layout.size());
  InitRng rng(24);
  mha.Init(p, &rng);
  const Index t = 4, batch = 3;
  const MatrixXd x = RandomMatrix(kDim, t * batch, 25);
  MatrixXd full(kDim, t * batch), last(kDim, batch), xq(kDim, batch);
  for (Index b = 0; b < batch; ++b) xq.col(b) = x.col(b * t + t - 1);
  MultiHeadAttention<double>::Cache cache;
  mha.Forward(p, x, x, t, t, full, &cache);
  mha.Forward(p, xq, x, 1, t, last, &cache);
  for (Index b = 0; b < batch; ++b) {
    EXPECT_LT((full.col(b * t + t - 1) - last.col(b)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

void CheckBlock(bool last_only) {
  const Index t = 4;
  for (Index batch : kBatches) {
    ParamLayout layout;
    TransformerBlock<double> block(kDim, 2, 7, config::ELU, last_only, &layout, "blk");
    VectorXd p(layout.size());
    InitRng rng(26);
    block.Init(p, &rng);
    // Non-trivial LayerNorm parameters.
    p += RandomMatrix(p.size(), 1, 27, -0.2, 0.2).col(0);
    TransformerBlock<double>::Cache cache;
    const Index out_cols = last_only ? batch : t * batch;
    auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
      MatrixXd y(kDim, out_cols);
      block.Forward(q, x, t, y, &cache);
      return y;
    };
    auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dy) {
      fwd(q, x);
      LayerGrads g{MatrixXd(kDim, t * batch), VectorXd::Zero(q.size())};
      block.Backward(q, x, dy, &cache, g.dx, g.dp);
      return g;
    };
    EXPECT_TRUE(CheckLayer(RandomMatrix(kDim, t * batch, 28, -2, 2), p, fwd, bwd))
        << "last_only " << last_only << " batch " << batch;
  }
}

TEST(TransformerBlockTest, GradcheckFullBlock) { CheckBlock(false); }
TEST(TransformerBlockTest, GradcheckLastTokenBlock) { CheckBlock(true); }

TEST(HistoryEncoderTest, Gradcheck) {
  const Index t = 4;
  for (int layers : {1, 2, 3}) {
    for (Index batch : kBatches) {
      ParamLayout layout;
      HistoryEncoder<double> enc(kDim, t, layers, 2, 5, config::ELU, &layout, "hist");
      VectorXd p(layout.size());
      InitRng rng(29);
      enc.Init(p, &rng);
      p += RandomMatrix(p.size(), 1, 30, -0.2, 0.2).col(0);
      HistoryEncoder<double>::Cache cache;
      auto fwd = [&](const VectorXd& q, const MatrixXd& x) {
        MatrixXd h(kDim, batch);
        enc.Forward(q, x, h, &cache);
        return h;
      };
      auto bwd = [&](const VectorXd& q, const MatrixXd& x, const MatrixXd& dh) {
        fwd(q, x);
        LayerGrads g{MatrixXd(kDim, t * batch), VectorXd::Zero(q.size())};
        enc.Backward(q, dh, &cache, g.dx, g.dp);
        return g;
      };
      EXPECT_TRUE(CheckLayer(RandomMatrix(kDim, t * batch, 31, -2, 2), p, fwd, bwd))
          << layers << " layers, batch " << batch;
    }
  }
}

TEST(HistoryEncoderTest, OutputDependsOnlyOnItsOwnSample) {
  ParamLayout layout;
  HistoryEncoder<double> enc(kDim, 3, 2, 2, 5, config::ELU, &layout, "hist");
  VectorXd p(layout.size());
  InitRng rng(32);
  enc.Init(p, &rng);
  MatrixXd x = RandomMatrix(kDim, 3 * 4, 33);
  MatrixXd h1(kDim, 4), h2(kDim, 4);
  HistoryEncoder<double>::Cache cache;
  enc.Forward(p, x, h1, &cache);
  x.middleCols(3, 3).setConstant(5);  // sample 1
  enc.Forward(p, x, h2, &cache);
  EXPECT_EQ(h1.col(0), h2.col(0));
  EXPECT_EQ(h1.col(2), h2.col(2));
  EXPECT_NE(h1.col(1), h2.col(1));
}

}  // namespace
}  // namespace rgmt::nn
