#include "deploy/robot/reference_stream.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rgmt::deploy {
namespace {

// A frame whose values are linear in t: x = 0.5 t, joint j = 0.01 j + 0.1 t, yaw = 0.2 t.
RefFrame Ramp(double t) {
  RefFrame f;
  f.t = t;
  f.root_pos = {0.5 * t, 0.0, 0.76};
  const double yaw = 0.2 * t;
  f.root_quat = {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
  for (int j = 0; j < sim::kNumJoints; ++j) f.joints[j] = 0.01 * j + 0.1 * t;
  return f;
}

ReferenceOptions Options() {
  ReferenceOptions o;
  o.dt = 0.02;
  o.half_window = 10;
  o.lookahead_frames = 10;
  o.stall_hold_s = 0.2;
  o.stall_fade_s = 1.0;
  return o;
}

TEST(ReferenceBufferTest, FixedMotionPlaysFromTheFirstFrameToTheLast) {
  ReferenceBuffer b(Options(), /*live=*/false);
  for (int i = 0; i < 50; ++i) b.Add(Ramp(i * 0.02), i, "file", 0);
  ASSERT_TRUE(b.ready());
  int steps = 0;
  for (; !b.finished(); ++steps) {
    b.Step(0);
    if (b.finished()) break;
    EXPECT_NEAR(b.At(0).frame.t, steps * 0.02, 1e-12);
  }
  EXPECT_EQ(steps, 50);
  // Tokens past the end hold the last frame.
  EXPECT_NEAR(b.At(10).frame.joints[0], Ramp(0.98).joints[0], 1e-12);
}

TEST(ReferenceBufferTest, LiveStartsOneLookaheadBehindTheNewestAndResamplesByTime) {
  ReferenceBuffer b(Options(), /*live=*/true);
  // A 30 Hz stream: frames every 1/30 s.
  int n = 0;
  for (; n * (1.0 / 30) < 0.19; ++n) b.Add(Ramp(n / 30.0), n, "s1", n / 30.0);
  EXPECT_FALSE(b.ready()) << "less than the 0.2 s lookahead arrived";
  for (; n * (1.0 / 30) < 0.5; ++n) b.Add(Ramp(n / 30.0), n, "s1", n / 30.0);
  ASSERT_TRUE(b.ready());
  b.Step(0.5);
  const double newest = (n - 1) / 30.0;
  EXPECT_NEAR(b.playback_time(), newest - 0.2, 1e-12);
  // Linear in t: interpolation at 50 Hz token times is exact.
  for (int k : {-10, -3, 0, 4, 10}) {
    const RefSample s = b.At(k);
    const double t = std::min(b.playback_time() + k * 0.02, newest);
    EXPECT_NEAR(s.frame.joints[7], Ramp(t).joints[7], 1e-9) << "token " << k;
    EXPECT_NEAR(s.frame.root_pos[0], 0.5 * t, 1e-9) << "token " << k;
  }
  // Velocities: 0.5 m/s along x, 0.2 rad/s of yaw.
  const RefSample s = b.At(-5);
  EXPECT_NEAR(s.lin_vel[0], 0.5, 1e-6);
  EXPECT_NEAR(s.lin_vel[1], 0.0, 1e-9);
  EXPECT_NEAR(s.ang_vel[2], 0.2, 1e-6);
  EXPECT_NEAR(s.ang_vel[0], 0.0, 1e-9);
}

TEST(ReferenceBufferTest, DuplicatesLateOutOfOrderGapsMalformedAndRestartsAreCountedNotFatal) {
  ReferenceBuffer b(Options(), /*live=*/true);
  for (int i = 0; i <= 20; ++i)
    ASSERT_EQ(b.Add(Ramp(i * 0.02), i, "s1", i * 0.02), ReferenceBuffer::Added::kAccepted);
  b.Step(0.4);  // playback at 0.2
  EXPECT_EQ(b.Add(Ramp(0.4), 20, "s1", 0.41), ReferenceBuffer::Added::kDuplicate);
  // 21 and 22 are lost on the way; 24 overtakes 23.
  EXPECT_EQ(b.Add(Ramp(0.48), 24, "s1", 0.42), ReferenceBuffer::Added::kAccepted);
  EXPECT_EQ(b.Add(Ramp(0.46), 23, "s1", 0.43), ReferenceBuffer::Added::kOutOfOrder);
  EXPECT_NEAR(b.At(10).frame.t, 0.4, 1e-9);
  // Far behind playback (its window starts at 0.2 - 0.2 = 0): late.
  RefFrame old = Ramp(-0.1);
  EXPECT_EQ(b.Add(old, 19, "s1", 0.44), ReferenceBuffer::Added::kDuplicate);
  EXPECT_EQ(b.Add(Ramp(-0.1), 100000, "s1", 0.44), ReferenceBuffer::Added::kLate);
  RefFrame bad = Ramp(0.5);
  bad.root_quat = {0, 0, 0, 0};
  EXPECT_EQ(b.Add(bad, 25, "s1", 0.45), ReferenceBuffer::Added::kMalformed);
  bad = Ramp(0.5);
  bad.joints[3] = std::nan("");
  EXPECT_EQ(b.Add(bad, 25, "s1", 0.45), ReferenceBuffer::Added::kMalformed);
  StreamCounters c = b.counters();
  EXPECT_EQ(c.received, 23);
  EXPECT_EQ(c.duplicates, 2);
  EXPECT_EQ(c.out_of_order, 1);
  EXPECT_EQ(c.late, 1);
  EXPECT_EQ(c.malformed, 2);
  EXPECT_EQ(c.gaps, 2) << "21 and 22 missing; 23 arrived late but arrived";
  // The source restarts (a new sender, timestamps from 0): the buffer starts over.
  EXPECT_EQ(b.Add(Ramp(0.0), 0, "s2", 0.5), ReferenceBuffer::Added::kRestarted);
  EXPECT_EQ(b.counters().restarts, 1);
  EXPECT_EQ(b.size(), 1u);
  EXPECT_FALSE(b.ready());
  for (int i = 1; i <= 12; ++i) b.Add(Ramp(i * 0.02), i, "s2", 0.5 + i * 0.02);
  ASSERT_TRUE(b.ready());
  b.Step(0.8);
  EXPECT_NEAR(b.playback_time(), 0.24 - 0.2, 1e-12);
}

TEST(ReferenceBufferTest, AStalledStreamHoldsThenFadesToStandingAndRecovers) {
  ReferenceBuffer b(Options(), /*live=*/true);
  for (int i = 0; i <= 20; ++i) b.Add(Ramp(i * 0.02), i, "s1", i * 0.02);
  double now = 0.4;
  b.Step(now);
  // Silence: within stall_hold_s the stream is not yet stalled (the window holds the newest).
  for (int k = 0; k < 9; ++k) b.Step(now += 0.02);
  EXPECT_FALSE(b.stalled());
  for (int k = 0; k < 3; ++k) b.Step(now += 0.02);
  EXPECT_TRUE(b.stalled());
  EXPECT_EQ(b.counters().stalls, 1);
  EXPECT_GT(b.fade(), 0.0);
  EXPECT_LT(b.fade(), 0.2);
  // Fade halfway: joints between the last frame and the default pose; no motion.
  while (b.fade() < 0.5) b.Step(now += 0.02);
  const RefSample half = b.At(0);
  const double last = Ramp(0.4).joints[5], stand = sim::kDefaultPose[5];
  EXPECT_NEAR(half.frame.joints[5], last + b.fade() * (stand - last), 1e-9);
  EXPECT_EQ(half.lin_vel[0], 0.0);
  // Fully faded: standing at the last root position, default height, level, same heading.
  while (b.fade() < 1.0) b.Step(now += 0.02);
  const RefSample s = b.At(3);
  for (int j = 0; j < sim::kNumJoints; ++j)
    EXPECT_NEAR(s.frame.joints[j], sim::kDefaultPose[j], 1e-9);
  EXPECT_NEAR(s.frame.root_pos[0], 0.5 * 0.4, 1e-9);
  EXPECT_NEAR(s.frame.root_pos[2], sim::kDefaultBaseHeight, 1e-9);
  const double yaw = 2 * std::atan2(s.frame.root_quat[3], s.frame.root_quat[0]);
  EXPECT_NEAR(yaw, 0.2 * 0.4, 1e-9);
  EXPECT_NEAR(s.frame.root_quat[1], 0.0, 1e-12);
  // The stream comes back: following again from the lookahead.
  b.Add(Ramp(0.42), 21, "s1", now);
  EXPECT_FALSE(b.stalled());
  EXPECT_EQ(b.fade(), 0.0);
  EXPECT_NEAR(b.playback_time(), 0.42 - 0.2, 1e-12);
  EXPECT_EQ(b.counters().resyncs, 1);
}

}  // namespace
}  // namespace rgmt::deploy
