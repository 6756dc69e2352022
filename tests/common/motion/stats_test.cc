#include "common/motion/stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/motion/import.h"
#include "common/motion/library.h"
#include "tests/common/motion/motion_testing.h"

namespace rgmt::motion {
namespace {

using motion_testing::AxisAngle;
using motion_testing::G1;

// 2 s at 50 Hz from qpos(t), built with Importer::FromQpos (already at 50 Hz).
Motion FromFn(const motion_testing::QposFn& fn, int frames = 100, double max_clip_s = 10) {
  std::vector<double> qpos(static_cast<size_t>(frames) * sim::kNq);
  for (int i = 0; i < frames; ++i) {
    motion_testing::DefaultQpos(&qpos[i * sim::kNq]);
    fn(i / 50.0, &qpos[i * sim::kNq]);
  }
  Importer importer(G1());
  ImportOptions o;
  o.max_clip_s = max_clip_s;
  o.source = "test";
  return importer.FromQpos(qpos, "m", o);
}

TEST(StatsTest, PercentileMatchesNumpy) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);
  EXPECT_NEAR(Percentile(v, 99), 99.01, 1e-12);
  EXPECT_NEAR(Percentile(v, 50), 50.5, 1e-12);
  EXPECT_EQ(Percentile(v, 100), 100);
  EXPECT_EQ(Percentile(v, 0), 1);
  EXPECT_EQ(Percentile({}, 99), 0);
  EXPECT_EQ(Percentile({7}, 99), 7);
}

TEST(StatsTest, KnownSpeeds) {
  // 0.5 m/s along x and y (|v| = 0.707), yaw at 1.5 rad/s, left elbow at 2 rad/s, waist at -0.5
  const Motion m = FromFn([](double t, double* q) {
    q[0] = 0.5 * t;
    q[1] = 0.5 * t;
    const double z[3] = {0, 0, 1};
    AxisAngle(z, 1.5 * t, q + 3);
    q[7 + 18] = 0.2 + 2.0 * t;
    q[7 + 12] = -0.5 * t;
  });
  const ClipStats s = ComputeClipStats(MotionView(m), 0, 0.05);
  EXPECT_EQ(s.motion, "m");
  EXPECT_EQ(s.source, "test");
  EXPECT_EQ(s.num_frames, 100);
  EXPECT_DOUBLE_EQ(s.duration_s, 2.0);
  EXPECT_NEAR(s.root_lin_speed_peak, std::sqrt(0.5), 1e-5);
  EXPECT_NEAR(s.root_lin_speed_p99, std::sqrt(0.5), 1e-5);
  EXPECT_NEAR(s.root_ang_speed_peak, 1.5, 1e-5);
  EXPECT_NEAR(s.root_ang_speed_p99, 1.5, 1e-5);
  EXPECT_NEAR(s.joint_speed_peak, 2.0, 1e-5);
  EXPECT_NEAR(s.joint_speed_p99, 2.0, 1e-5);
  EXPECT_EQ(s.airborne_ratio, 0);  // the feet move together with the root: always grounded
}

TEST(StatsTest, PeakAndPercentileDiffer) {
  // the elbow sweeps at 1 rad/s with a 0.2-rad step at frame 100 of 200: central differences
  // put 1 + 0.2 / 0.04 = 6 rad/s on frames 99 and 100 only, so p99 stays near 1
  const Motion m = FromFn(
      [](double t, double* q) {
        const int i = static_cast<int>(std::lround(t * 50));
        q[7 + 18] = 0.2 + 1.0 * t + (i >= 100 ? 0.2 : 0.0);
      },
      200);
  const ClipStats s = ComputeClipStats(MotionView(m), 0, 0.05);
  EXPECT_NEAR(s.joint_speed_peak, 6.0, 1e-4);
  EXPECT_NEAR(s.joint_speed_p99, 1.0 + 0.01 * 5.0, 1e-4);  // rank 197.01 of 199
}

TEST(StatsTest, AirborneRatio) {
  // the whole robot 10 cm up for frames 50..69: both feet above ground + 5 cm for 20 of 100
  const Motion m = FromFn([](double t, double* q) {
    const int i = static_cast<int>(std::lround(t * 50));
    if (i >= 50 && i < 70) q[2] += 0.10;
  });
  EXPECT_NEAR(ComputeClipStats(MotionView(m), 0, 0.05).airborne_ratio, 0.20, 1e-12);
  EXPECT_NEAR(ComputeClipStats(MotionView(m), 0, 0.12).airborne_ratio, 0.0, 1e-12);
}

TEST(StatsTest, OneFootUpIsNotAirborne) {
  const Motion m = FromFn([](double t, double* q) {
    if (t > 1.0) q[7 + 0] = -1.2;  // left hip flexed: the left foot lifts, the right stays
  });
  EXPECT_EQ(ComputeClipStats(MotionView(m), 0, 0.05).airborne_ratio, 0);
}

TEST(StatsTest, GroundLevelIsPerClip) {
  // clip 0 (frames 0..49) stands at 0.76, clip 1 (50..99) at 0.96: both clips grounded
  const Motion m = FromFn(
      [](double t, double* q) {
        if (t >= 1.0 - 1e-9) q[2] += 0.2;
      },
      100, 1.0);
  ASSERT_EQ(m.clips_size(), 2);
  const std::vector<ClipStats> stats = [&] {
    MotionLibrary lib = NewLibrary(1.0);
    EXPECT_TRUE(AddMotion(m, &lib).ok());
    return ComputeLibraryStats(lib, 0.05);
  }();
  ASSERT_EQ(stats.size(), 2u);
  EXPECT_EQ(stats[1].clip, 1);
  EXPECT_EQ(stats[1].start_frame, 50);
  EXPECT_EQ(stats[0].airborne_ratio, 0);
  EXPECT_EQ(stats[1].airborne_ratio, 0);
}

}  // namespace
}  // namespace rgmt::motion
