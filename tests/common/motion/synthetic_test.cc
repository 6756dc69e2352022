#include "common/motion/synthetic.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/motion/stats.h"
#include "common/util/files.h"
#include "tests/common/motion/motion_testing.h"
#include "tests/testing/testing.h"

namespace rgmt::motion {
namespace {

using motion_testing::G1;

constexpr int kLeftFoot = 3;   // kTrackedBodies index of left_ankle_roll_link
constexpr int kRightFoot = 6;  // right_ankle_roll_link

const std::vector<SyntheticMotion>& Generated() {
  static const std::vector<SyntheticMotion>* motions = [] {
    StatusOr<std::vector<SyntheticMotion>> m = GenerateShippedMotions(G1());
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    return new std::vector<SyntheticMotion>(m.ok() ? *m : std::vector<SyntheticMotion>());
  }();
  return *motions;
}

// The generated motions imported at 50 Hz, by name.
const std::map<std::string, Motion>& Imported() {
  static const std::map<std::string, Motion>* out = [] {
    auto* map = new std::map<std::string, Motion>();
    Importer importer(G1());
    ImportOptions o;
    o.source = kSyntheticSource;
    for (const SyntheticMotion& s : Generated()) {
      StatusOr<Motion> m = importer.ImportCsv(s.frames, s.name, s.name + ".csv", o);
      EXPECT_TRUE(m.ok()) << m.status().ToString();
      if (m.ok()) (*map)[s.name] = *m;
    }
    return map;
  }();
  return *out;
}

// The default-pose foot heights: the ground level of every synthetic motion.
double GroundZ(int foot) {
  sim::DataPtr d = sim::MakeData(G1());
  sim::SetDefaultPose(G1(), d.get());
  return d->xpos[3 * sim::TrackedBodyIds(G1())[foot] + 2];
}

TEST(SyntheticTest, NamesAndDurations) {
  std::map<std::string, int> frames;
  for (const SyntheticMotion& m : Generated()) frames[m.name] = m.frames.num_frames;
  EXPECT_EQ(frames, (std::map<std::string, int>{{"stand", 200},
                                                {"squat", 200},
                                                {"walk_in_place", 300},
                                                {"arm_swing", 200},
                                                {"small_jump", 150}}));
}

TEST(SyntheticTest, ShippedCsvsMatchTheGenerator) {
  for (const SyntheticMotion& m : Generated()) {
    const std::string path = AssetPath("motions/" + m.name + ".csv");
    StatusOr<CsvMotion> shipped = ReadMotionCsv(path);
    ASSERT_TRUE(shipped.ok()) << shipped.status().ToString();
    ASSERT_EQ(shipped->num_frames, m.frames.num_frames) << path;
    double worst = 0;
    for (size_t k = 0; k < m.frames.values.size(); ++k) {
      worst = std::max(worst, std::abs(shipped->values[k] - m.frames.values[k]));
    }
    EXPECT_LT(worst, 1e-6) << path << " is stale: rgmt motion generate -o common/assets/motions";
  }
}

TEST(SyntheticTest, JointsStayInRange) {
  const mjModel* m = G1();
  for (const SyntheticMotion& s : Generated()) {
    for (int i = 0; i < s.frames.num_frames; ++i) {
      for (int j = 0; j < sim::kNumJoints; ++j) {
        const double v = s.frames.frame(i)[kCsvJointColumn + j];
        ASSERT_GE(v, m->jnt_range[2 * (j + 1)]) << s.name << " " << i << " " << sim::kJointNames[j];
        ASSERT_LE(v, m->jnt_range[2 * (j + 1) + 1])
            << s.name << " " << i << " " << sim::kJointNames[j];
      }
    }
  }
}

TEST(SyntheticTest, FeetStayPlantedOnTheGround) {
  const double ground[2] = {GroundZ(kLeftFoot), GroundZ(kRightFoot)};
  for (const char* name : {"stand", "squat", "arm_swing"}) {
    const MotionView v(Imported().at(name));
    const float* start[2] = {v.body_pos(0, kLeftFoot), v.body_pos(0, kRightFoot)};
    for (int i = 0; i < v.num_frames(); ++i) {
      for (int f = 0; f < 2; ++f) {
        const float* p = v.body_pos(i, f == 0 ? kLeftFoot : kRightFoot);
        ASSERT_NEAR(p[2], ground[f], 1e-5) << name << " frame " << i;
        ASSERT_NEAR(p[0], start[f][0], 1e-5) << name << " frame " << i << ": the foot slides";
        ASSERT_NEAR(p[1], start[f][1], 1e-5) << name << " frame " << i << ": the foot slides";
        // the sole keeps its default-pose orientation
        const float* q = v.body_quat(i, f == 0 ? kLeftFoot : kRightFoot);
        const float* q0 = v.body_quat(0, f == 0 ? kLeftFoot : kRightFoot);
        for (int k = 0; k < 4; ++k)
          ASSERT_NEAR(q[k], q0[k], 1e-5) << name << " frame " << i << ": the sole tilts";
      }
    }
  }
}

TEST(SyntheticTest, WalkInPlaceLiftsOneFootAtATime) {
  const MotionView v(Imported().at("walk_in_place"));
  const double ground[2] = {GroundZ(kLeftFoot), GroundZ(kRightFoot)};
  double max_lift[2] = {0, 0};
  for (int i = 0; i < v.num_frames(); ++i) {
    const double lift[2] = {v.body_pos(i, kLeftFoot)[2] - ground[0],
                            v.body_pos(i, kRightFoot)[2] - ground[1]};
    ASSERT_LT(std::min(lift[0], lift[1]), 1e-5) << "frame " << i << ": both feet up";
    ASSERT_GT(std::min(lift[0], lift[1]), -1e-5) << "frame " << i << ": a foot below ground";
    for (int f = 0; f < 2; ++f) max_lift[f] = std::max(max_lift[f], lift[f]);
  }
  EXPECT_NEAR(max_lift[0], 0.08, 1e-3);
  EXPECT_NEAR(max_lift[1], 0.08, 1e-3);
  EXPECT_EQ(ComputeClipStats(v, 0, 0.05).airborne_ratio, 0);
}

TEST(SyntheticTest, SmallJumpHasAFlightPhase) {
  const MotionView v(Imported().at("small_jump"));
  const ClipStats s = ComputeClipStats(v, 0, 0.05);
  EXPECT_GT(s.airborne_ratio, 0.05);
  EXPECT_LT(s.airborne_ratio, 0.2);
  EXPECT_GT(s.root_lin_speed_peak, 1.0);  // takeoff ~1.5 m/s
  const double ground = GroundZ(kLeftFoot);
  for (int i : {0, v.num_frames() - 1}) EXPECT_NEAR(v.body_pos(i, kLeftFoot)[2], ground, 1e-5);
  for (int i = 0; i < v.num_frames(); ++i) {
    ASSERT_GT(v.body_pos(i, kLeftFoot)[2], ground - 1e-5) << "frame " << i;
  }
}

TEST(SyntheticTest, StandIsStill) {
  const ClipStats s = ComputeClipStats(MotionView(Imported().at("stand")), 0, 0.05);
  EXPECT_EQ(s.root_lin_speed_peak, 0);
  EXPECT_EQ(s.joint_speed_peak, 0);
}

TEST(SyntheticTest, WriteCreatesTheFolder) {
  rgmt::testing::TempDir dir;
  StatusOr<std::vector<std::string>> paths = WriteSyntheticMotions(Generated(), dir.File("a/b"));
  ASSERT_TRUE(paths.ok()) << paths.status().ToString();
  ASSERT_EQ(paths->size(), 5u);
  EXPECT_EQ((*paths)[0], dir.File("a/b/stand.csv"));
  EXPECT_TRUE(ReadMotionCsv((*paths)[4]).ok());
}

}  // namespace
}  // namespace rgmt::motion
