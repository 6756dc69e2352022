#include "common/metrics/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rgmt::metrics {
namespace {

// A 3-body trajectory: root moving along x, limbs swinging.
std::vector<double> Frame(int t) {
  const double s = 0.02 * t;
  return {s, 0, 0.8, s + 0.1 * std::sin(s), 0.2, 0.5, s, -0.2 + 0.05 * std::cos(3 * s), 0.1};
}

TEST(MetricsTest, KinematicReplayIsZero) {
  RolloutTracker tr(3);
  for (int t = 0; t < 50; ++t) tr.AddFrame(Frame(t), Frame(t));
  const RolloutMetrics m = tr.Finish(true);
  EXPECT_TRUE(m.success);
  EXPECT_EQ(m.frames, 50);
  EXPECT_DOUBLE_EQ(m.mpjpe_mm, 0);
  EXPECT_DOUBLE_EQ(m.dvel_mm, 0);
  EXPECT_DOUBLE_EQ(m.dacc_mm, 0);
}

TEST(MetricsTest, ConstantLimbOffsetGivesKnownMpjpeAndNoVelocityError) {
  // Bodies 1 and 2 off by (3, 4, 0) cm: |offset| = 50 mm; root exact. MPJPE averages over
  // all 3 bodies: (0 + 50 + 50) / 3.
  RolloutTracker tr(3);
  for (int t = 0; t < 20; ++t) {
    std::vector<double> robot = Frame(t);
    for (int b = 1; b < 3; ++b) {
      robot[3 * b] += 0.03;
      robot[3 * b + 1] += 0.04;
    }
    tr.AddFrame(robot, Frame(t));
  }
  const RolloutMetrics m = tr.Finish(true);
  EXPECT_NEAR(m.mpjpe_mm, 100.0 / 3, 1e-9);
  EXPECT_NEAR(m.dvel_mm, 0, 1e-9);
  EXPECT_NEAR(m.dacc_mm, 0, 1e-9);
}

TEST(MetricsTest, WholeBodyShiftIsNotAPoseError) {
  RolloutTracker tr(3);
  for (int t = 0; t < 10; ++t) {
    std::vector<double> robot = Frame(t);
    for (double& v : robot) v += 0.5;
    tr.AddFrame(robot, Frame(t));
  }
  EXPECT_NEAR(tr.Finish(true).mpjpe_mm, 0, 1e-9);
}

TEST(MetricsTest, DriftGivesKnownVelocityAndAccelerationErrors) {
  // Robot error grows by 2 mm/frame along z on every body: d_vel = 2 mm/frame, d_acc = 0;
  // then quadratic growth 1 mm/frame^2: d_acc = 1.
  RolloutTracker lin(3), quad(3);
  for (int t = 0; t < 30; ++t) {
    std::vector<double> a = Frame(t), b = Frame(t);
    for (int k = 0; k < 3; ++k) {
      a[3 * k + 2] += 0.002 * t;
      b[3 * k + 2] += 0.0005 * t * t;
    }
    lin.AddFrame(a, Frame(t));
    quad.AddFrame(b, Frame(t));
  }
  EXPECT_NEAR(lin.Finish(true).dvel_mm, 2.0, 1e-9);
  EXPECT_NEAR(lin.Finish(true).dacc_mm, 0.0, 1e-9);
  EXPECT_NEAR(quad.Finish(true).dacc_mm, 1.0, 1e-9);
}

TEST(MetricsTest, SummaryAndMeanStd) {
  std::vector<RolloutMetrics> r(2);
  r[0] = {true, 10, 20, 2, 1};
  r[1] = {false, 30, 40, 4, 3};
  const Summary s = Summarize(r);
  EXPECT_EQ(s.rollouts, 2);
  EXPECT_DOUBLE_EQ(s.success_rate, 50);
  EXPECT_DOUBLE_EQ(s.mpjpe_mm, (20 * 10 + 40 * 30) / 40.0);
  EXPECT_DOUBLE_EQ(s.dvel_mm, (2 * 9 + 4 * 29) / 38.0);
  EXPECT_DOUBLE_EQ(s.dacc_mm, (1 * 8 + 3 * 28) / 36.0);
  const std::vector<double> v = {1, 3};
  EXPECT_DOUBLE_EQ(MeanAndStd(v).mean, 2);
  EXPECT_DOUBLE_EQ(MeanAndStd(v).std, 1);
}

}  // namespace
}  // namespace rgmt::metrics
