#include "common/motion/import.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/motion/motion_view.h"
#include "common/motion/quat.h"
#include "tests/common/motion/motion_testing.h"
#include "tests/testing/testing.h"

namespace rgmt::motion {
namespace {

using motion_testing::AxisAngle;
using motion_testing::G1;
using motion_testing::SampleCsv;

constexpr double kZ[3] = {0, 0, 1};
constexpr double kX[3] = {1, 0, 0};

// Root translating at (0.3, -0.1, 0.02) m/s, yawing at 1.2 rad/s, joint j moving at
// 0.05 * (j % 5) rad/s away from the default pose.
void LinearRotating(double t, double* q) {
  q[0] = 0.3 * t;
  q[1] = -0.1 * t;
  q[2] = 0.76 + 0.02 * t;
  AxisAngle(kZ, 1.2 * t, q + 3);
  for (int j = 0; j < sim::kNumJoints; ++j) q[7 + j] = sim::kDefaultPose[j] + 0.05 * (j % 5) * t;
}

// The root tilted 0.3 rad about x, then yawing at 0.8 rad/s about world z; joints fixed.
void TiltedYaw(double t, double* q) {
  double yaw[4];
  double tilt[4];
  AxisAngle(kZ, 0.8 * t, yaw);
  AxisAngle(kX, 0.3, tilt);
  mju_mulQuat(q + 3, yaw, tilt);
}

ImportOptions Options(double source_fps) {
  ImportOptions o;
  o.source_fps = source_fps;
  o.source = "test";
  return o;
}

std::string ImportError(const CsvMotion& csv, const ImportOptions& options) {
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsv(csv, "walk", "walk.csv", options);
  EXPECT_FALSE(m.ok());
  if (m.ok()) return "";
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  return m.status().message();
}

CsvMotion Standing(int n) {
  return SampleCsv(n, 50, [](double, double*) {});
}

TEST(ImportValidationTest, ZeroQuaternion) {
  CsvMotion csv = Standing(3);
  for (int k = 3; k < 7; ++k) csv.values[1 * kCsvColumns + k] = 0;
  EXPECT_EQ(ImportError(csv, Options(50)),
            "walk.csv:2: columns 4-7 (root quaternion x y z w) are all zero");
}

TEST(ImportValidationTest, NonUnitQuaternion) {
  CsvMotion csv = Standing(4);
  csv.values[2 * kCsvColumns + 6] = 0.5;  // qw of line 3
  EXPECT_EQ(ImportError(csv, Options(50)),
            "walk.csv:3: columns 4-7 (root quaternion x y z w) have norm 0.500, must be within 0.1 "
            "of 1");
}

TEST(ImportValidationTest, SlightlyNonUnitQuaternionIsNormalised) {
  CsvMotion csv = Standing(2);
  csv.values[6] = 1.05;
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsv(csv, "walk", "walk.csv", Options(50));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_NEAR(m->root_quat(0), 1.0f, 1e-7);
}

TEST(ImportValidationTest, JointFarOutsideItsRange) {
  CsvMotion csv = Standing(3);
  csv.values[1 * kCsvColumns + kCsvJointColumn + 3] = 4.0;  // left knee, range [-0.087, 2.88]
  EXPECT_EQ(ImportError(csv, Options(50)),
            "walk.csv:2: column 11 (left_knee_joint) is 4.000 rad, outside the range [-0.087, "
            "2.880] by more than 0.5 rad");
  csv.values[1 * kCsvColumns + kCsvJointColumn + 3] = 0.669;
  csv.values[2 * kCsvColumns + kCsvJointColumn + 28] = -2.5;  // right wrist yaw [-1.614, 1.614]
  EXPECT_EQ(ImportError(csv, Options(50)),
            "walk.csv:3: column 36 (right_wrist_yaw_joint) is -2.500 rad, outside the range "
            "[-1.614, 1.614] by more than 0.5 rad");
}

TEST(ImportValidationTest, JointSlightlyOutsideItsRangeIsAccepted) {
  CsvMotion csv = Standing(2);
  csv.values[kCsvJointColumn + 3] = -0.3;  // knee 0.21 below its lower limit, tolerance 0.5
  Importer importer(G1());
  EXPECT_TRUE(importer.ImportCsv(csv, "walk", "walk.csv", Options(50)).ok());
}

TEST(ImportValidationTest, FpsMustBePositive) {
  EXPECT_EQ(ImportError(Standing(3), Options(0)), "walk.csv: fps (0) must be > 0");
  EXPECT_EQ(ImportError(Standing(3), Options(-30)), "walk.csv: fps (-30) must be > 0");
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsvFile("/nonexistent/walk.csv", Options(0));
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().message(), "/nonexistent/walk.csv: fps (0) must be > 0");
}

TEST(ImportValidationTest, EmptyInput) {
  EXPECT_EQ(ImportError(CsvMotion(), Options(50)), "walk.csv: file is empty (no frames)");
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("empty.csv");
  rgmt::testing::WriteText(path, "");
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsvFile(path, Options(30));
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().message(), path + ": file is empty (no frames)");
}

TEST(ResampleTest, FrameCount) {
  EXPECT_EQ(ResampledFrameCount(31, 30, 50), 51);
  EXPECT_EQ(ResampledFrameCount(1, 30, 50), 1);
  EXPECT_EQ(ResampledFrameCount(264, 50, 50), 264);
  EXPECT_EQ(ResampledFrameCount(7840, 30, 50), 13066);
  EXPECT_EQ(ResampledFrameCount(101, 100, 50), 51);
}

TEST(ResampleTest, ThirtyToFiftyHzIsExactForLinearAndConstantRateMotion) {
  const CsvMotion csv = SampleCsv(31, 30, LinearRotating);
  const std::vector<double> out = ResampleQpos(CsvToQpos(csv), 30, 50);
  ASSERT_EQ(out.size(), 51u * sim::kNq);
  for (int k = 0; k < 51; ++k) {
    double want[sim::kNq];
    motion_testing::DefaultQpos(want);
    LinearRotating(k / 50.0, want);
    for (int c = 0; c < sim::kNq; ++c) {
      ASSERT_NEAR(out[k * sim::kNq + c], want[c], 1e-12) << "frame " << k << " qpos " << c;
    }
  }
}

TEST(ResampleTest, ImportedMotionHoldsTheInterpolatedValues) {
  Importer importer(G1());
  StatusOr<Motion> m =
      importer.ImportCsv(SampleCsv(31, 30, LinearRotating), "lin", "lin.csv", Options(30));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const MotionView view(*m);
  ASSERT_EQ(view.num_frames(), 51);
  EXPECT_EQ(m->source_frames(), 31);
  EXPECT_EQ(m->source_fps(), 30);
  EXPECT_EQ(view.fps(), 50);
  for (int k : {0, 1, 7, 25, 50}) {
    double want[sim::kNq];
    double got[sim::kNq];
    motion_testing::DefaultQpos(want);
    LinearRotating(k / 50.0, want);
    view.Qpos(k, got);
    for (int c = 0; c < sim::kNq; ++c) EXPECT_NEAR(got[c], want[c], 2e-6) << k << " " << c;
  }
}

TEST(ResampleTest, EqualRatesKeepTheFrames) {
  const CsvMotion csv = SampleCsv(20, 50, LinearRotating);
  const std::vector<double> qpos = CsvToQpos(csv);
  EXPECT_EQ(ResampleQpos(qpos, 50, 50), qpos);
}

TEST(QuatTest, Slerp) {
  double a[4];
  double b[4];
  double got[4];
  double want[4];
  AxisAngle(kZ, 0.0, a);
  AxisAngle(kZ, M_PI / 2, b);
  QuatSlerp(a, b, 0.25, got);
  AxisAngle(kZ, M_PI / 8, want);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(got[k], want[k], 1e-12);
  // -b is the same rotation: the shorter arc gives the same answer up to sign
  const double neg_b[4] = {-b[0], -b[1], -b[2], -b[3]};
  QuatSlerp(a, neg_b, 0.25, got);
  EXPECT_NEAR(QuatAngle(got, want), 0.0, 1e-7);
  QuatSlerp(a, b, 0.0, got);
  EXPECT_NEAR(QuatAngle(got, a), 0.0, 1e-7);
  QuatSlerp(a, b, 1.0, got);
  EXPECT_NEAR(QuatAngle(got, b), 0.0, 1e-7);
  // an arbitrary pair: the angle splits in proportion and the result is unit
  double c[4];
  const double axis[3] = {0.6, 0.0, 0.8};
  AxisAngle(axis, 2.5, c);
  QuatSlerp(a, c, 0.3, got);
  EXPECT_NEAR(QuatAngle(a, got), 0.75, 1e-12);
  EXPECT_NEAR(QuatAngle(got, c), 1.75, 1e-12);
  EXPECT_NEAR(mju_norm(got, 4), 1.0, 1e-12);
}

TEST(QuatTest, WorldAngularVelocity) {
  double a[4];
  double b[4];
  double w[3];
  const double axis[3] = {0.0, 0.6, 0.8};
  AxisAngle(axis, 0.4, a);
  double step[4];
  AxisAngle(kZ, 0.05, step);
  mju_mulQuat(b, step, a);  // b = exp(omega dt) * a with omega = 2.5 z, dt = 0.02
  QuatWorldAngularVelocity(a, b, 0.02, w);
  EXPECT_NEAR(w[0], 0, 1e-12);
  EXPECT_NEAR(w[1], 0, 1e-12);
  EXPECT_NEAR(w[2], 2.5, 1e-12);
  const double neg_b[4] = {-b[0], -b[1], -b[2], -b[3]};
  QuatWorldAngularVelocity(a, neg_b, 0.02, w);
  EXPECT_NEAR(w[2], 2.5, 1e-12);
}

TEST(VelocityTest, ConstantVelocityMotion) {
  Importer importer(G1());
  StatusOr<Motion> m =
      importer.ImportCsv(SampleCsv(60, 50, LinearRotating), "lin", "lin.csv", Options(50));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const MotionView view(*m);
  for (int i = 0; i < view.num_frames(); ++i) {  // ends included: one-sided there
    EXPECT_NEAR(view.root_lin_vel(i)[0], 0.3, 1e-5);
    EXPECT_NEAR(view.root_lin_vel(i)[1], -0.1, 1e-5);
    EXPECT_NEAR(view.root_lin_vel(i)[2], 0.02, 1e-5);
    EXPECT_NEAR(view.root_ang_vel(i)[0], 0, 1e-5);
    EXPECT_NEAR(view.root_ang_vel(i)[1], 0, 1e-5);
    EXPECT_NEAR(view.root_ang_vel(i)[2], 1.2, 1e-5);
    for (int j = 0; j < sim::kNumJoints; ++j) {
      ASSERT_NEAR(view.joint_vel(i)[j], 0.05 * (j % 5), 1e-5) << "frame " << i << " joint " << j;
    }
  }
}

TEST(VelocityTest, QvelFollowsMujocoFreeJointConvention) {
  Importer importer(G1());
  StatusOr<Motion> m =
      importer.ImportCsv(SampleCsv(50, 50, TiltedYaw), "yaw", "yaw.csv", Options(50));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const MotionView view(*m);
  const mjModel* model = G1();
  for (int i : {0, 10, 30, 48}) {
    // world angular velocity stored; qvel[3:6] in the body frame, as mj_differentiatePos
    EXPECT_NEAR(view.root_ang_vel(i)[2], 0.8, 1e-5);
    double qvel[sim::kNv];
    view.Qvel(i, qvel);
    EXPECT_NEAR(qvel[3], 0.0, 1e-5);
    EXPECT_NEAR(qvel[4], 0.8 * std::sin(0.3), 1e-5);
    EXPECT_NEAR(qvel[5], 0.8 * std::cos(0.3), 1e-5);
    double q0[sim::kNq];
    double q1[sim::kNq];
    view.Qpos(i, q0);
    view.Qpos(i + 1, q1);
    double fd[sim::kNv];
    mj_differentiatePos(model, fd, view.dt_s(), q0, q1);
    for (int k = 0; k < sim::kNv; ++k)
      EXPECT_NEAR(qvel[k], fd[k], 2e-4) << "frame " << i << " dof " << k;
  }
}

TEST(VelocityTest, SingleFrameHasZeroVelocities) {
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsv(Standing(1), "pose", "pose.csv", Options(30));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->num_frames(), 1);
  ASSERT_EQ(m->clips_size(), 1);
  for (float v : m->root_lin_vel()) EXPECT_EQ(v, 0);
  for (float v : m->joint_vel()) EXPECT_EQ(v, 0);
  for (float v : m->body_ang_vel()) EXPECT_EQ(v, 0);
}

TEST(KinematicsTest, BodyPosesEqualMjKinematicsOfTheFrame) {
  Importer importer(G1());
  StatusOr<Motion> m =
      importer.ImportCsv(SampleCsv(40, 30, LinearRotating), "lin", "lin.csv", Options(30));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const MotionView view(*m);
  const mjModel* model = G1();
  sim::DataPtr d = sim::MakeData(model);
  const std::array<int, sim::kNumTracked> ids = sim::TrackedBodyIds(model);
  for (int i : {0, 13, 40, view.num_frames() - 1}) {
    view.Qpos(i, d->qpos);
    mj_kinematics(model, d.get());
    for (int b = 0; b < sim::kNumTracked; ++b) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(view.body_pos(i, b)[k], d->xpos[3 * ids[b] + k], 1e-5) << i << " " << b;
      }
      // same rotation: q or -q, component by component
      const float* q = view.body_quat(i, b);
      const double* x = d->xquat + 4 * ids[b];
      const double sign = q[0] * x[0] + q[1] * x[1] + q[2] * x[2] + q[3] * x[3] < 0 ? -1 : 1;
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(q[k], sign * x[k], 1e-5) << i << " " << b;
    }
  }
}

TEST(KinematicsTest, RigidMotionGivesEveryBodyTheRootAngularVelocity) {
  Importer importer(G1());
  StatusOr<Motion> m =
      importer.ImportCsv(SampleCsv(50, 50, TiltedYaw), "yaw", "yaw.csv", Options(50));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const MotionView view(*m);
  for (int i = 0; i < view.num_frames(); ++i) {
    for (int b = 0; b < sim::kNumTracked; ++b) {
      EXPECT_NEAR(view.body_ang_vel(i, b)[0], 0, 1e-4);
      EXPECT_NEAR(view.body_ang_vel(i, b)[1], 0, 1e-4);
      EXPECT_NEAR(view.body_ang_vel(i, b)[2], 0.8, 1e-4);
      // v = omega x r about the vertical axis through the root: |v| = 0.8 * horizontal radius
      const float* p = view.body_pos(i, b);
      const float* r = view.root_pos(i);
      const double radius = std::hypot(p[0] - r[0], p[1] - r[1]);
      const float* v = view.body_lin_vel(i, b);
      EXPECT_NEAR(std::hypot(v[0], v[1]), 0.8 * radius, 2e-3 * (1 + radius)) << i << " " << b;
    }
  }
}

TEST(ClipTest, CutsIntoPiecesOfAtMostMaxClip) {
  auto frames = [](const std::vector<Clip>& clips) {
    std::vector<int> out;
    for (const Clip& c : clips) out.push_back(c.num_frames());
    return out;
  };
  EXPECT_EQ(frames(CutClips(1250, 50, 10)), (std::vector<int>{500, 500, 250}));
  EXPECT_EQ(frames(CutClips(1251, 50, 10)), (std::vector<int>{500, 500, 251}));
  EXPECT_EQ(frames(CutClips(500, 50, 10)), (std::vector<int>{500}));
  EXPECT_EQ(frames(CutClips(264, 50, 10)), (std::vector<int>{264}));
  EXPECT_EQ(frames(CutClips(1, 50, 10)), (std::vector<int>{1}));
  EXPECT_EQ(frames(CutClips(7, 50, 0.05)), (std::vector<int>{2, 2, 2, 1}));
  const std::vector<Clip> clips = CutClips(1250, 50, 10);
  EXPECT_EQ(clips[1].start_frame(), 500);
  EXPECT_EQ(clips[2].start_frame(), 1000);
}

TEST(ClipTest, TwentyFiveSecondMotionGivesTenTenFive) {
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsv(Standing(1250), "long", "long.csv", Options(50));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const MotionView view(*m);
  ASSERT_EQ(view.num_clips(), 3);
  EXPECT_DOUBLE_EQ(view.clip(0).num_frames() / view.fps(), 10.0);
  EXPECT_DOUBLE_EQ(view.clip(1).num_frames() / view.fps(), 10.0);
  EXPECT_DOUBLE_EQ(view.clip(2).num_frames() / view.fps(), 5.0);
  EXPECT_DOUBLE_EQ(view.duration_s(), 25.0);
}

TEST(ImportTest, FileNameGivesTheMotionName) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("wave_hello.csv");
  rgmt::testing::WriteText(path, FormatMotionCsv(SampleCsv(10, 30, LinearRotating)));
  Importer importer(G1());
  StatusOr<Motion> m = importer.ImportCsvFile(path, Options(30));
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->name(), "wave_hello");
  EXPECT_EQ(m->origin(), path);
  EXPECT_EQ(m->source(), "test");
  EXPECT_EQ(m->num_frames(), ResampledFrameCount(10, 30, 50));
}

TEST(ImportTest, OptionsFromConfigTakeTheConfigDefaults) {
  const ImportOptions o = ImportOptions::FromConfig(config::MotionConfig(), 30, "lafan1");
  EXPECT_EQ(o.fps, 50);
  EXPECT_EQ(o.max_clip_s, 10);
  EXPECT_EQ(o.joint_range_tolerance_rad, 0.5);
  EXPECT_EQ(o.quaternion_norm_tolerance, 0.1);
  EXPECT_EQ(o.source_fps, 30);
  EXPECT_EQ(o.source, "lafan1");
  EXPECT_TRUE(o.Validate().ok());
}

}  // namespace
}  // namespace rgmt::motion
