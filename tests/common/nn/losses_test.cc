// Values and gradient checks of the diagonal Gaussian and the learner's loss terms, in double,
// batch 1 and 7.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "common/nn/gaussian.h"
#include "common/nn/losses.h"
#include "tests/common/nn/gradcheck.h"

namespace rgmt::nn {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using testing::CheckJacobian;
using testing::RandomMatrix;

constexpr Index kA = 3;
constexpr Index kBatches[] = {1, 7};

// Packs (mean, log_std) into one vector and back.
VectorXd Pack(const MatrixXd& mean, const VectorXd& log_std) {
  VectorXd z(mean.size() + log_std.size());
  z << mean.reshaped(), log_std;
  return z;
}
MatrixXd MeanOf(const VectorXd& z, Index batch) { return z.head(kA * batch).reshaped(kA, batch); }
VectorXd LogStdOf(const VectorXd& z) { return z.tail(kA); }

TEST(GaussianTest, LogProbEntropyAndKlValues) {
  MatrixXd mean(2, 1), a(2, 1);
  mean << 0.5, -1;
  a << 1, 0;
  VectorXd log_std(2);
  log_std << std::log(0.5), 0;
  VectorXd lp(1);
  GaussianLogProb<double>(mean, log_std, a, lp);
  const double want = -0.5 * (1.0 + 1.0) - std::log(0.5) - std::log(2 * std::numbers::pi);
  EXPECT_NEAR(lp(0), want, 1e-12);
  EXPECT_NEAR(GaussianEntropy<double>(log_std),
              std::log(0.5) + 1.0 * (1 + std::log(2 * std::numbers::pi)), 1e-12);
  VectorXd kl(1);
  GaussianKl<double>(mean, log_std, mean, log_std, kl);
  EXPECT_NEAR(kl(0), 0, 1e-15);
  MatrixXd mean2 = mean;
  mean2(0) += 1;
  GaussianKl<double>(mean, log_std, mean2, log_std, kl);
  EXPECT_NEAR(kl(0), 0.5 * 1 / 0.25, 1e-12);  // (dmu)^2 / (2 sigma^2)
  MatrixXd noise(2, 1), out(2, 1);
  noise << 2, -1;
  GaussianSample<double>(mean, log_std, noise, out);
  EXPECT_NEAR(out(0), 1.5, 1e-15);
  EXPECT_NEAR(out(1), -2, 1e-15);
}

TEST(GaussianTest, GradcheckLogProb) {
  for (Index batch : kBatches) {
    const MatrixXd mean0 = RandomMatrix(kA, batch, 40);
    const VectorXd log_std0 = RandomMatrix(kA, 1, 41, -1, 0.5).col(0);
    const MatrixXd actions = RandomMatrix(kA, batch, 42, -2, 2);
    auto f = [&](const VectorXd& z) {
      VectorXd lp(batch);
      GaussianLogProb<double>(MeanOf(z, batch), LogStdOf(z), actions, lp);
      return lp;
    };
    auto vjp = [&](const VectorXd& dlp) {
      MatrixXd dmean = MatrixXd::Zero(kA, batch);
      VectorXd dls = VectorXd::Zero(kA);
      GaussianLogProbBackward<double>(mean0, log_std0, actions, dlp, dmean, dls);
      return Pack(dmean, dls);
    };
    EXPECT_TRUE(CheckJacobian(f, vjp, Pack(mean0, log_std0))) << "batch " << batch;
  }
}

TEST(PpoSurrogateTest, ValueMatchesTheDefinition) {
  VectorXd lp(3), old(3), adv(3), w = VectorXd::Constant(3, 1.0 / 3), dlp = VectorXd::Zero(3);
  lp << std::log(1.5), std::log(0.5), 0;
  old << 0, 0, 0;
  adv << 1, 1, -2;
  // ratio 1.5 with A > 0 is clipped to 1.2; ratio 0.5 with A > 0 is not (min keeps 0.5).
  const double loss = PpoSurrogateLoss<double>(lp, old, adv, w, 0.2, dlp);
  EXPECT_NEAR(loss, (-1.2 - 0.5 + 2.0) / 3, 1e-12);
  EXPECT_EQ(dlp(0), 0);
  EXPECT_NEAR(dlp(1), -0.5 / 3, 1e-12);
  EXPECT_NEAR(dlp(2), 2.0 / 3, 1e-12);
}

TEST(PpoSurrogateTest, GradcheckFromTheGaussian) {
  for (Index batch : kBatches) {
    const MatrixXd mean0 = RandomMatrix(kA, batch, 43, -0.3, 0.3);
    const VectorXd log_std0 = RandomMatrix(kA, 1, 44, -0.5, 0).col(0);
    const MatrixXd actions = RandomMatrix(kA, batch, 45);
    const VectorXd adv = RandomMatrix(batch, 1, 46, -2, 2).col(0);
    const VectorXd w = VectorXd::Constant(batch, 1.0 / batch);
    // Old log-probs spread the ratios over clipped and unclipped samples, away from the kinks.
    VectorXd old(batch);
    GaussianLogProb<double>(mean0, log_std0, actions, old);
    for (Index i = 0; i < batch; ++i) old(i) += (i % 3 == 0) ? 0.05 : (i % 3 == 1 ? -0.6 : 0.6);
    auto f = [&](const VectorXd& z) {
      MatrixXd dm = MatrixXd::Zero(kA, batch);
      VectorXd dl = VectorXd::Zero(kA);
      return VectorXd::Constant(1, PpoSurrogateLoss<double>(MeanOf(z, batch), LogStdOf(z), actions,
                                                            old, adv, w, 0.2, dm, dl));
    };
    auto vjp = [&](const VectorXd& dy) {
      MatrixXd dm = MatrixXd::Zero(kA, batch);
      VectorXd dl = VectorXd::Zero(kA);
      PpoSurrogateLoss<double>(mean0, log_std0, actions, old, adv, w, 0.2, dm, dl);
      return VectorXd(dy(0) * Pack(dm, dl));
    };
    EXPECT_TRUE(CheckJacobian(f, vjp, Pack(mean0, log_std0))) << "batch " << batch;
  }
}

TEST(ValueLossTest, ClippedAndUnclippedValuesAndGradcheck) {
  for (double clip : {0.2, 0.0}) {
    for (Index batch : kBatches) {
      const VectorXd old = RandomMatrix(batch, 1, 47).col(0);
      const VectorXd ret = RandomMatrix(batch, 1, 48, -2, 2).col(0);
      const VectorXd w = VectorXd::Constant(batch, 1.0 / batch);
      VectorXd v0 = old;
      for (Index i = 0; i < batch; ++i) v0(i) += (i % 2 == 0) ? 0.05 : 0.7;  // in and out of clip
      auto f = [&](const VectorXd& v) {
        VectorXd dv = VectorXd::Zero(batch);
        return VectorXd::Constant(1, ValueLoss<double>(v, old, ret, w, clip, dv));
      };
      auto vjp = [&](const VectorXd& dy) {
        VectorXd dv = VectorXd::Zero(batch);
        ValueLoss<double>(v0, old, ret, w, clip, dv);
        return VectorXd(dy(0) * dv);
      };
      EXPECT_TRUE(CheckJacobian(f, vjp, v0)) << "clip " << clip << " batch " << batch;
    }
  }
  VectorXd v(2), old(2), ret(2), w = VectorXd::Ones(2), dv = VectorXd::Zero(2);
  v << 1.0, 0.0;
  old << 0.0, 0.0;
  ret << 0.0, 1.0;
  // Sample 0: unclipped error 1, clipped 0.2 -> max 1. Sample 1: both 1.
  EXPECT_NEAR(ValueLoss<double>(v, old, ret, w, 0.2, dv), 2.0, 1e-12);
  EXPECT_NEAR(ValueLoss<double>(v, old, ret, w, 0.0, dv), 2.0, 1e-12);
}

TEST(EntropyLossTest, ValueAndGradcheck) {
  const VectorXd log_std0 = RandomMatrix(kA, 1, 49).col(0);
  const double scale = -0.005;
  auto f = [&](const VectorXd& ls) {
    VectorXd d = VectorXd::Zero(kA);
    return VectorXd::Constant(1, EntropyLoss<double>(ls, scale, d));
  };
  auto vjp = [&](const VectorXd& dy) {
    VectorXd d = VectorXd::Zero(kA);
    EntropyLoss<double>(log_std0, scale, d);
    return VectorXd(dy(0) * d);
  };
  EXPECT_TRUE(CheckJacobian(f, vjp, log_std0));
  VectorXd d = VectorXd::Zero(kA);
  EXPECT_NEAR(EntropyLoss<double>(log_std0, scale, d), scale * GaussianEntropy<double>(log_std0),
              1e-15);
}

TEST(ConsolidationLossTest, ValueAndGradcheck) {
  for (Index batch : kBatches) {
    const MatrixXd ref = RandomMatrix(kA, batch, 50);
    const MatrixXd mean0 = RandomMatrix(kA, batch, 51);
    VectorXd w = VectorXd::Constant(batch, 1.0 / batch);
    if (batch > 1) w(0) = 0;  // a masked sample
    auto f = [&](const VectorXd& z) {
      MatrixXd d = MatrixXd::Zero(kA, batch);
      return VectorXd::Constant(1, ConsolidationLoss<double>(z.reshaped(kA, batch), ref, w, d));
    };
    auto vjp = [&](const VectorXd& dy) {
      MatrixXd d = MatrixXd::Zero(kA, batch);
      ConsolidationLoss<double>(mean0, ref, w, d);
      return VectorXd(dy(0) * d.reshaped());
    };
    EXPECT_TRUE(CheckJacobian(f, vjp, mean0.reshaped())) << "batch " << batch;
    MatrixXd d = MatrixXd::Zero(kA, batch);
    double want = 0;
    for (Index i = batch > 1 ? 1 : 0; i < batch; ++i)
      want += (mean0.col(i) - ref.col(i)).squaredNorm() / batch;
    EXPECT_NEAR(ConsolidationLoss<double>(mean0, ref, w, d), want, 1e-12);
  }
}

}  // namespace
}  // namespace rgmt::nn
