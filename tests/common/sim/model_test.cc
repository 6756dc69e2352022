#include "common/sim/model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <regex>
#include <string>

#include "common/util/files.h"
#include "tests/common/sim/stand_controller.h"
#include "tests/testing/testing.h"

namespace rgmt::sim {
namespace {

using sim_test::ApplyPd;
using sim_test::BalanceAction;
using sim_test::BeyondMimicGains;
using sim_test::PdGains;

// Joint ranges (rad) of Unitree's g1_29dof.xml, in joint order.
// clang-format off
constexpr double kUnitreeRange[kNumJoints][2] = {
    {-2.5307, 2.8798},   {-0.5236, 2.9671},   {-2.7576, 2.7576},   {-0.087267, 2.8798},
    {-0.87267, 0.5236},  {-0.2618, 0.2618},                                            // left leg
    {-2.5307, 2.8798},   {-2.9671, 0.5236},   {-2.7576, 2.7576},   {-0.087267, 2.8798},
    {-0.87267, 0.5236},  {-0.2618, 0.2618},                                            // right leg
    {-2.618, 2.618},     {-0.52, 0.52},       {-0.52, 0.52},                           // waist
    {-3.0892, 2.6704},   {-1.5882, 2.2515},   {-2.618, 2.618},     {-1.0472, 2.0944},
    {-1.97222, 1.97222}, {-1.61443, 1.61443}, {-1.61443, 1.61443},                     // left arm
    {-3.0892, 2.6704},   {-2.2515, 1.5882},   {-2.618, 2.618},     {-1.0472, 2.0944},
    {-1.97222, 1.97222}, {-1.61443, 1.61443}, {-1.61443, 1.61443},                     // right arm
};
// clang-format on

// Total mass (kg) of Unitree's g1_29dof.xml: the sum of its 30 inertial masses (pelvis and
// 29 links; its geoms add none), computed with
//   grep -o 'mass="[^"]*"' g1_29dof.xml | awk -F'"' '{s += $2} END {printf "%.6f", s}'
constexpr double kReferenceTotalMass = 35.112142;

// Unitree's MJCF: $RGMT_REFERENCE_G1_XML, else shared/reference/unitree_g1/g1_29dof.xml of
// the workplace (beside shared/motions/g1), else "" (the tests that read it skip).
std::string ReferenceXmlPath() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("RGMT_REFERENCE_G1_XML"); env && *env) {
    return fs::exists(env) ? env : "";
  }
  const std::string motions = rgmt::testing::SharedMotionsDir();
  if (motions.empty()) return "";
  const fs::path path =
      fs::path(motions).parent_path().parent_path() / "reference" / "unitree_g1" / "g1_29dof.xml";
  return fs::exists(path) ? path.string() : "";
}

// One loaded G1 model for the whole suite.
class G1ModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    StatusOr<ModelPtr> m = LoadG1Model();
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = std::move(m).value().release();
  }
  static void TearDownTestSuite() {
    mj_deleteModel(model_);
    model_ = nullptr;
  }
  void SetUp() override { ASSERT_NE(model_, nullptr) << "the G1 model did not load"; }
  static const mjModel* model() { return model_; }

 private:
  static mjModel* model_;
};
mjModel* G1ModelTest::model_ = nullptr;

TEST_F(G1ModelTest, HasG1Layout) {
  const mjModel* m = model();
  EXPECT_EQ(m->nq, 36);
  EXPECT_EQ(m->nv, 35);
  EXPECT_EQ(m->nu, 29);
  EXPECT_EQ(m->njnt, 30);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.002);
  EXPECT_TRUE(ValidateG1Layout(m).ok()) << ValidateG1Layout(m).ToString();
  EXPECT_GE(mj_name2id(m, mjOBJ_SITE, "imu"), 0);
  EXPECT_EQ(m->site_bodyid[mj_name2id(m, mjOBJ_SITE, "imu")], 1);  // on the pelvis
}

TEST_F(G1ModelTest, JointsAreHingesInUnitreeOrderWithUnitreeRanges) {
  const mjModel* m = model();
  EXPECT_EQ(m->jnt_type[0], mjJNT_FREE);
  for (int i = 0; i < kNumJoints; ++i) {
    const int j = i + 1;
    SCOPED_TRACE(kJointNames[i]);
    EXPECT_STREQ(mj_id2name(m, mjOBJ_JOINT, j), kJointNames[i]);
    EXPECT_EQ(m->jnt_type[j], mjJNT_HINGE);
    EXPECT_EQ(m->jnt_qposadr[j], 7 + i);
    EXPECT_EQ(m->jnt_dofadr[j], 6 + i);
    EXPECT_TRUE(m->jnt_limited[j]);
    EXPECT_NEAR(m->jnt_range[2 * j], kUnitreeRange[i][0], 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * j + 1], kUnitreeRange[i][1], 1e-9);
    // axes: pitch, knee and elbow about y, roll about x, yaw about z (as Unitree's)
    const std::string name = kJointNames[i];
    const int axis = name.find("roll") != std::string::npos  ? 0
                     : name.find("yaw") != std::string::npos ? 2
                                                             : 1;
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(m->jnt_axis[3 * j + k], k == axis ? 1.0 : 0.0);
    EXPECT_GE(kDefaultPose[i], kUnitreeRange[i][0]);
    EXPECT_LE(kDefaultPose[i], kUnitreeRange[i][1]);
  }
}

TEST_F(G1ModelTest, ArmatureEffortAndMotorsAsDocumented) {
  const mjModel* m = model();
  // the documented figures themselves
  EXPECT_DOUBLE_EQ(kEffortLimit[1], 139.0);  // left hip roll
  EXPECT_DOUBLE_EQ(kEffortLimit[3], 139.0);  // left knee
  EXPECT_DOUBLE_EQ(kEffortLimit[7], 139.0);  // right hip roll
  EXPECT_DOUBLE_EQ(kEffortLimit[9], 139.0);  // right knee
  EXPECT_DOUBLE_EQ(kEffortLimit[0], 88.0);   // hip pitch
  EXPECT_DOUBLE_EQ(kEffortLimit[4], 50.0);   // ankle pitch
  EXPECT_DOUBLE_EQ(kEffortLimit[13], 50.0);  // waist roll
  EXPECT_DOUBLE_EQ(kEffortLimit[19], 25.0);  // wrist roll
  EXPECT_DOUBLE_EQ(kEffortLimit[20], 5.0);   // wrist pitch
  EXPECT_DOUBLE_EQ(kArmature[3], 0.025101925);
  EXPECT_DOUBLE_EQ(kArmature[12], 0.010177520);
  EXPECT_DOUBLE_EQ(kArmature[14], 0.00721945);
  EXPECT_DOUBLE_EQ(kArmature[18], 0.003609725);
  EXPECT_DOUBLE_EQ(kArmature[28], 0.00425);
  for (int i = 0; i < kNumJoints; ++i) {
    SCOPED_TRACE(kJointNames[i]);
    EXPECT_NEAR(m->dof_armature[6 + i], kArmature[i], 1e-12);
    EXPECT_GT(m->dof_damping[6 + i], 0.0);
    EXPECT_LE(m->dof_damping[6 + i], 0.1);
    EXPECT_LE(m->dof_frictionloss[6 + i], 0.2);
    EXPECT_STREQ(mj_id2name(m, mjOBJ_ACTUATOR, i), kJointNames[i]);
    EXPECT_EQ(m->actuator_trntype[i], mjTRN_JOINT);
    EXPECT_EQ(m->actuator_trnid[2 * i], i + 1);
    EXPECT_EQ(m->actuator_dyntype[i], mjDYN_NONE);
    EXPECT_EQ(m->actuator_biastype[i], mjBIAS_NONE);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 1.0);
    EXPECT_DOUBLE_EQ(m->actuator_gainprm[mjNGAIN * i], 1.0);
    EXPECT_TRUE(m->actuator_ctrllimited[i]);
    EXPECT_TRUE(m->actuator_forcelimited[i]);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], -kEffortLimit[i]);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], kEffortLimit[i]);
    EXPECT_DOUBLE_EQ(m->actuator_forcerange[2 * i], -kEffortLimit[i]);
    EXPECT_DOUBLE_EQ(m->actuator_forcerange[2 * i + 1], kEffortLimit[i]);
  }
}

TEST_F(G1ModelTest, TotalMassMatchesUnitree) {
  const double total = model()->body_subtreemass[0];
  EXPECT_NEAR(total, kReferenceTotalMass, 0.05 * kReferenceTotalMass);
  EXPECT_NEAR(total, kReferenceTotalMass, 1e-6);  // we use their inertials as they are
}

// With Unitree's file at hand: its masses sum to the hard-coded figure, each of its bodies
// has our mass, and each of its joints our range.
// Compiled in only when CMake found the workplace's copy of Unitree's file at configure time
// (RGMT_HAVE_UNITREE_XML), so a checkout without it has no such test rather than a skipped one.
#ifdef RGMT_HAVE_UNITREE_XML
TEST_F(G1ModelTest, FiguresMatchUnitreeFile) {
  const std::string path = ReferenceXmlPath();
  ASSERT_FALSE(path.empty()) << "Unitree's g1_29dof.xml was found at configure time but not now";
  StatusOr<std::string> text = ReadFile(path);
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  const mjModel* m = model();

  double sum = 0.0;
  const std::regex mass_re("mass=\"([^\"]+)\"");
  for (std::sregex_iterator it(text->begin(), text->end(), mass_re), end; it != end; ++it) {
    sum += std::stod((*it)[1].str());
  }
  EXPECT_NEAR(sum, kReferenceTotalMass, 1e-6);
  EXPECT_NEAR(m->body_subtreemass[0], sum, 0.05 * sum);

  const std::regex body_re(
      "<body name=\"(\\w+)\"[^>]*>[^<]*(?:<site[^>]*>[^<]*)?<inertial[^>]*mass=\"([^\"]+)\"");
  int bodies = 0;
  for (std::sregex_iterator it(text->begin(), text->end(), body_re), end; it != end; ++it) {
    const int b = mj_name2id(m, mjOBJ_BODY, (*it)[1].str().c_str());
    ASSERT_GE(b, 0) << (*it)[1].str();
    EXPECT_NEAR(m->body_mass[b], std::stod((*it)[2].str()), 1e-9) << (*it)[1].str();
    ++bodies;
  }
  EXPECT_EQ(bodies, 30);

  const std::regex joint_re("<joint name=\"(\\w+)\"[^>]*\\srange=\"(\\S+) (\\S+)\"");
  int joints = 0;
  for (std::sregex_iterator it(text->begin(), text->end(), joint_re), end; it != end; ++it) {
    const int j = mj_name2id(m, mjOBJ_JOINT, (*it)[1].str().c_str());
    ASSERT_GE(j, 1) << (*it)[1].str();
    EXPECT_STREQ(kJointNames[joints], (*it)[1].str().c_str());  // same order
    EXPECT_NEAR(m->jnt_range[2 * j], std::stod((*it)[2].str()), 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * j + 1], std::stod((*it)[3].str()), 1e-9);
    ++joints;
  }
  EXPECT_EQ(joints, kNumJoints);
}
#endif  // RGMT_HAVE_UNITREE_XML

TEST_F(G1ModelTest, TrackedAndAnchorBodies) {
  const mjModel* m = model();
  const std::array<int, kNumTracked> ids = TrackedBodyIds(m);
  EXPECT_EQ(ids[0], 1);
  for (int i = 0; i < kNumTracked; ++i) {
    EXPECT_STREQ(mj_id2name(m, mjOBJ_BODY, ids[i]), kTrackedBodies[i]);
  }
  EXPECT_STREQ(mj_id2name(m, mjOBJ_BODY, AnchorBodyId(m)), "torso_link");
  EXPECT_NE(std::find(ids.begin(), ids.end(), AnchorBodyId(m)), ids.end());
}

// Lowest point (m) of the sole box of a foot body.
double SoleHeight(const mjModel* m, const mjData* d, int foot_body) {
  const int g = m->body_geomadr[foot_body];
  EXPECT_EQ(m->geom_type[g], mjGEOM_BOX);
  double lowest = 1e9;
  for (int c = 0; c < 8; ++c) {
    const mjtNum* s = m->geom_size + 3 * g;
    const mjtNum corner[3] = {c & 1 ? s[0] : -s[0], c & 2 ? s[1] : -s[1], c & 4 ? s[2] : -s[2]};
    mjtNum world[3];
    mju_mulMatVec(world, d->geom_xmat + 9 * g, corner, 3, 3);
    lowest = std::min(lowest, world[2] + d->geom_xpos[3 * g + 2]);
  }
  return lowest;
}

TEST_F(G1ModelTest, DefaultPoseHasFlatFeetJustAboveTheFloor) {
  const mjModel* m = model();
  DataPtr d = MakeData(m);
  d->qpos[7] = 1.0;
  d->time = 3.0;
  SetDefaultPose(m, d.get());
  EXPECT_EQ(d->time, 0.0);
  EXPECT_DOUBLE_EQ(d->qpos[2], kDefaultBaseHeight);
  EXPECT_DOUBLE_EQ(d->qpos[3], 1.0);
  for (int i = 0; i < kNumJoints; ++i) EXPECT_DOUBLE_EQ(d->qpos[7 + i], kDefaultPose[i]);
  for (int i = 0; i < m->nv; ++i) EXPECT_EQ(d->qvel[i], 0.0);
  for (const char* foot : kFootBodies) {
    SCOPED_TRACE(foot);
    const int b = mj_name2id(m, mjOBJ_BODY, foot);
    const double sole = SoleHeight(m, d.get(), b);
    EXPECT_GE(sole, 0.0);
    EXPECT_LE(sole, 0.005);
    // the sole is level: hip pitch + knee + ankle pitch of the default pose cancel
    EXPECT_GT(d->xmat[9 * b + 8], std::cos(0.01));
  }
  EXPECT_EQ(d->ncon, 0);
}

struct StandResult {
  double min_base_z = 1e9;      // m
  double max_base_z = -1e9;     // m
  double min_torso_up = 1e9;    // z component of the torso's z axis
  double min_pelvis_up = 1e9;   // same for the pelvis
  double max_foot_slip = 0.0;   // m, horizontal, of either foot
  double final_max_qvel = 0.0;  // rad/s or m/s
  bool feet_on_floor = false;   // both soles touch the floor at the end
  int bad_warnings = 0;         // BADQACC + BADQPOS + BADQVEL
  double time = 0.0;            // s, d->time at the end (a silent reset would zero it)
};

bool TouchesFloor(const mjModel* m, const mjData* d, int geom) {
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    if ((con.geom1 == geom && m->geom_bodyid[con.geom2] == 0) ||
        (con.geom2 == geom && m->geom_bodyid[con.geom1] == 0)) {
      return true;
    }
  }
  return false;
}

// Stands from `d`'s state for `seconds` at the model's dt, with the balance action or
// (balance false) with a = 0; `push` N on the torso along +x from 2.0 s to 2.1 s.
StandResult Stand(const mjModel* m, mjData* d, double seconds, bool balance, double push = 0.0) {
  const PdGains gains = BeyondMimicGains();
  BalanceAction action(m, gains);
  const int torso = AnchorBodyId(m);
  const int feet[2] = {m->body_geomadr[mj_name2id(m, mjOBJ_BODY, kFootBodies[0])],
                       m->body_geomadr[mj_name2id(m, mjOBJ_BODY, kFootBodies[1])]};
  const double foot0[2][2] = {{d->geom_xpos[3 * feet[0]], d->geom_xpos[3 * feet[0] + 1]},
                              {d->geom_xpos[3 * feet[1]], d->geom_xpos[3 * feet[1] + 1]}};
  StandResult r;
  const int steps = static_cast<int>(std::lround(seconds / m->opt.timestep));
  for (int s = 0; s < steps; ++s) {
    ApplyPd(gains, balance ? action.Targets(m, d) : kDefaultPose, d);
    const bool pushing = d->time >= 2.0 && d->time < 2.1;
    d->xfrc_applied[6 * torso] = pushing ? push : 0.0;
    mj_step(m, d);
    r.min_base_z = std::min(r.min_base_z, d->qpos[2]);
    r.max_base_z = std::max(r.max_base_z, d->qpos[2]);
    r.min_torso_up = std::min(r.min_torso_up, d->xmat[9 * torso + 8]);
    r.min_pelvis_up = std::min(r.min_pelvis_up, d->xmat[9 * 1 + 8]);
    for (int k = 0; k < 2; ++k) {
      const double dx = d->geom_xpos[3 * feet[k]] - foot0[k][0];
      const double dy = d->geom_xpos[3 * feet[k] + 1] - foot0[k][1];
      r.max_foot_slip = std::max(r.max_foot_slip, std::hypot(dx, dy));
    }
  }
  for (int i = 0; i < m->nv; ++i)
    r.final_max_qvel = std::max(r.final_max_qvel, std::abs(d->qvel[i]));
  r.feet_on_floor = TouchesFloor(m, d, feet[0]) && TouchesFloor(m, d, feet[1]);
  r.bad_warnings = d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADQPOS].number +
                   d->warning[mjWARN_BADQVEL].number;
  r.time = d->time;
  return r;
}

void ExpectStood(const StandResult& r, double seconds) {
  EXPECT_EQ(r.bad_warnings, 0);
  EXPECT_NEAR(r.time, seconds, 1e-6);
  EXPECT_GT(r.min_base_z, 0.6);
  EXPECT_LT(r.max_base_z, 0.8);
  EXPECT_GT(r.min_torso_up, std::cos(0.25));
  EXPECT_GT(r.min_pelvis_up, std::cos(0.35));
  EXPECT_LT(r.max_foot_slip, 0.03);
  EXPECT_TRUE(r.feet_on_floor);
}

TEST_F(G1ModelTest, DefaultPoseStandsFiveSecondsUnderPd) {
  const mjModel* m = model();
  DataPtr d = MakeData(m);
  SetDefaultPose(m, d.get());
  const StandResult r = Stand(m, d.get(), 5.0, /*balance=*/true);
  ExpectStood(r, 5.0);
  EXPECT_LT(r.final_max_qvel, 0.05);  // settled
  EXPECT_GT(r.min_base_z, 0.72);      // knees sag ~0.16 rad under load, no more
}

TEST_F(G1ModelTest, StandIsRobustToPerturbedStartsAndPushes) {
  const mjModel* m = model();
  DataPtr d = MakeData(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> joint(-0.05, 0.05);  // rad
  std::uniform_real_distribution<double> base(-0.15, 0.15);   // m/s, rad/s
  for (int trial = 0; trial < 6; ++trial) {
    SCOPED_TRACE("perturbed start " + std::to_string(trial));
    SetDefaultPose(m, d.get());
    for (int i = 0; i < kNumJoints; ++i) d->qpos[7 + i] += joint(rng);
    for (int i = 0; i < 6; ++i) d->qvel[i] = base(rng);
    mj_forward(m, d.get());
    ExpectStood(Stand(m, d.get(), 5.0, /*balance=*/true), 5.0);
  }
  for (const double push : {40.0, -40.0}) {  // N for 0.1 s on the torso: 4 N s
    SCOPED_TRACE("push " + std::to_string(push));
    SetDefaultPose(m, d.get());
    ExpectStood(Stand(m, d.get(), 5.0, /*balance=*/true, push), 5.0);
  }
}

// With a = 0 the joint PD alone holds the pose only briefly (see BalanceAction), but the
// landing is clean: feet down, knees sag, nothing blows up.
TEST_F(G1ModelTest, ZeroActionPdLandsCleanly) {
  const mjModel* m = model();
  DataPtr d = MakeData(m);
  SetDefaultPose(m, d.get());
  const StandResult r = Stand(m, d.get(), 0.5, /*balance=*/false);
  EXPECT_EQ(r.bad_warnings, 0);
  EXPECT_GT(r.min_base_z, 0.7);
  EXPECT_GT(r.min_torso_up, std::cos(0.25));
  EXPECT_TRUE(r.feet_on_floor);
  EXPECT_LT(r.max_foot_slip, 0.01);
}

TEST(LoadModelTest, MissingFileNamesIt) {
  const std::string path = "/nonexistent/rgmt/g1.xml";
  StatusOr<ModelPtr> m = LoadModel(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.status().message().rfind(path + ": ", 0), 0u) << m.status().message();
  EXPECT_NE(m.status().message().find("no such file"), std::string::npos);
}

TEST(LoadModelTest, MalformedXmlNamesFileAndMujocoError) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("broken.xml");
  rgmt::testing::WriteText(path, "<mujoco>\n  <worldbody>\n    <body name=\"a\">\n</mujoco>\n");
  StatusOr<ModelPtr> m = LoadModel(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  const std::string& msg = m.status().message();
  EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << msg;
  EXPECT_NE(msg.find("XML"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

TEST(LoadModelTest, UnknownElementNamesFileAndMujocoError) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("unknown.xml");
  rgmt::testing::WriteText(path, "<mujoco><worldbody><bogus/></worldbody></mujoco>\n");
  StatusOr<ModelPtr> m = LoadModel(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().message().rfind(path + ": ", 0), 0u) << m.status().message();
  EXPECT_NE(m.status().message().find("bogus"), std::string::npos) << m.status().message();
}

TEST(LoadModelTest, OtherModelFailsG1Layout) {
  rgmt::testing::TempDir dir;
  const std::string path = dir.File("ball.xml");
  rgmt::testing::WriteText(path,
                           "<mujoco><worldbody><body name=\"ball\"><freejoint/>"
                           "<geom type=\"sphere\" size=\"0.1\"/></body></worldbody></mujoco>\n");
  StatusOr<ModelPtr> m = LoadModel(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const Status s = ValidateG1Layout(m->get());
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("nq (7) must be 36"), std::string::npos) << s.message();
}

// A word without digits that differs on each call (the handler counts per kind, per process).
std::string UniqueWord() {
  static int calls = 0;
  std::string word = "w";
  for (int n = calls++; n > 0; n /= 26) word.push_back(static_cast<char>('a' + n % 26));
  return word;
}

TEST(MujocoHandlersTest, WarningBecomesALogLine) {
  InstallMujocoHandlers();
  const std::string text = "rgmt model_test warning " + UniqueWord();
  ::testing::internal::CaptureStderr();
  mju_warning(text.c_str());
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("MuJoCo warning: " + text), std::string::npos) << err;
}

TEST(MujocoHandlersTest, RepeatedWarningsAreThrottledPerKind) {
  InstallMujocoHandlers();
  ::testing::internal::CaptureStderr();
  // warnings differing only in their digits are one kind
  const std::string kind = "rgmt throttle test " + UniqueWord() + " at ";
  for (int i = 0; i < 50; ++i) mju_warning((kind + std::to_string(i)).c_str());
  mju_warning(("rgmt another kind " + UniqueWord()).c_str());
  const std::string err = ::testing::internal::GetCapturedStderr();
  const long lines = std::count(err.begin(), err.end(), '\n');
  EXPECT_EQ(lines, 3 + 1 + 1) << err;  // three, the tenth, and the other kind
  EXPECT_NE(err.find("(10 times)"), std::string::npos) << err;
  EXPECT_NE(err.find("rgmt another kind"), std::string::npos) << err;
}

// A diverged state is a counted warning and a log line, not a hang or a silent reset only.
TEST_F(G1ModelTest, BadStateWarningIsLogged) {
  const mjModel* m = model();
  DataPtr d = MakeData(m);
  SetDefaultPose(m, d.get());
  d->qpos[7] = std::nan("");
  ::testing::internal::CaptureStderr();
  mj_step(m, d.get());
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(d->warning[mjWARN_BADQPOS].number, 1);
  EXPECT_NE(err.find("MuJoCo warning"), std::string::npos) << err;
}

TEST(MujocoHandlersDeathTest, FatalErrorLogsAndAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        InstallMujocoHandlers();
        mju_error("rgmt model_test fatal");
      },
      "MuJoCo fatal error: rgmt model_test fatal");
}

}  // namespace
}  // namespace rgmt::sim
