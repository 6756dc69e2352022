#include "common/env/reward.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "tests/common/env/env_testing.h"

namespace rgmt::env {
namespace {

BodyState MakeState() {
  BodyState s;
  for (int b = 0; b < sim::kNumTracked; ++b) {
    s.pos[b] = {0.1 * b, 0.05 * (b % 3), 0.3 + 0.05 * b};
    // The anchor's reference orientation is the identity so hand-computed values stay exact.
    const double angle = b == AnchorIndex() ? 0.0 : 0.1 * b;
    s.quat[b] = {std::cos(angle / 2), 0, 0, std::sin(angle / 2)};
    s.lin_vel[b] = {0.2, -0.1 * b, 0.0};
    s.ang_vel[b] = {0.0, 0.3, -0.05 * b};
  }
  return s;
}

struct Inputs {
  std::array<double, sim::kNumJoints> action{}, prev{}, q{}, lo, hi;
  Inputs() {
    lo.fill(-1.0);
    hi.fill(1.0);
  }
  RewardInputs Make(const BodyState* robot, const BodyState* ref) {
    RewardInputs in;
    in.robot = robot;
    in.ref = ref;
    in.action = action.data();
    in.prev_action = prev.data();
    in.joint_pos = q.data();
    in.soft_lower = lo.data();
    in.soft_upper = hi.data();
    return in;
  }
};

config::RewardConfig Defaults() { return config::ParseRunConfig("", "t")->env().reward(); }

TEST(RewardTest, ExactlyOnTheReferenceGivesOneAndZero) {
  const BodyState ref = MakeState();
  Inputs x;
  double terms[kNumRewardTerms];
  RewardInputs in = x.Make(&ref, &ref);
  ComputeRewardTerms(in, Defaults(), terms);
  for (int t = kAnchorOrientation; t <= kBodyAngularVelocity; ++t)
    EXPECT_DOUBLE_EQ(terms[t], 1.0) << RewardTermName(t);
  for (int t = kActionRate; t < kNumRewardTerms; ++t)
    EXPECT_DOUBLE_EQ(terms[t], 0.0) << RewardTermName(t);
  // Weighted: (0.5 + 4 * 1.0) * 0.02.
  EXPECT_NEAR(WeightedReward(terms, Defaults(), 0.02), 4.5 * 0.02, 1e-12);
}

// The table is the one list of terms: in enum order, each name once, and the names map back.
TEST(RewardTest, TheTableListsEveryTermOnceInEnumOrder) {
  std::set<std::string> names;
  for (int k = 0; k < kNumRewardTerms; ++k) {
    const RewardTermSpec& t = RewardTerms()[static_cast<size_t>(k)];
    EXPECT_EQ(t.term, k);
    EXPECT_NE(t.weight, nullptr) << t.name;
    EXPECT_TRUE(names.insert(t.name).second) << t.name;
    EXPECT_EQ(RewardTermIndex(t.name), k);
    EXPECT_STREQ(RewardTermName(k), t.name);
  }
  // The five tracking terms carry a kernel width, the four penalties none.
  for (int k = 0; k < kNumRewardTerms; ++k) {
    EXPECT_EQ(RewardTerms()[static_cast<size_t>(k)].sigma != nullptr, k <= kBodyAngularVelocity)
        << RewardTermName(k);
  }
  EXPECT_EQ(RewardTermIndex("no_such_term"), -1);
  EXPECT_STREQ(RewardTermName(kNumRewardTerms), "?");
}

// Sums travel by name: reordered names land on their own terms, unknown ones are skipped.
TEST(RewardTest, TermSumsAddByName) {
  double terms[kNumRewardTerms] = {};
  const std::vector<std::string> names = {"feet_slip", "not_a_term", "anchor_ori"};
  const std::vector<double> sums = {3.0, 7.0, 5.0};
  EXPECT_EQ(AddTermsByName(names, sums, terms), 1);
  EXPECT_EQ(AddTermsByName(names, sums, terms), 1);
  EXPECT_DOUBLE_EQ(terms[kFeetSlip], 6.0);
  EXPECT_DOUBLE_EQ(terms[kAnchorOrientation], 10.0);
  for (int k = kBodyPosition; k < kFeetSlip; ++k) EXPECT_EQ(terms[k], 0.0) << RewardTermName(k);
}

// The weighted sum reads each term's weight through the table: moving one weight moves the
// reward by exactly that term's value.
TEST(RewardTest, EachWeightScalesItsOwnTerm) {
  double terms[kNumRewardTerms];
  for (int k = 0; k < kNumRewardTerms; ++k) terms[k] = 0.25 * (k + 1);
  const config::RewardConfig base = Defaults();
  for (int k = 0; k < kNumRewardTerms; ++k) {
    config::RewardConfig c = base;
    c.set_scale_by_step_dt(false);
    const double before = WeightedReward(terms, c, 0.02);
    // RewardConfig's fields 1..9 are the weights, in term order.
    const google::protobuf::FieldDescriptor* f = c.GetDescriptor()->FindFieldByNumber(k + 1);
    ASSERT_NE(f, nullptr);
    ASSERT_NE(f->name().find("_weight"), std::string::npos) << f->name();
    c.GetReflection()->SetDouble(&c, f, c.GetReflection()->GetDouble(c, f) + 1.0);
    EXPECT_NEAR(WeightedReward(terms, c, 0.02) - before, terms[k], 1e-12) << f->name();
  }
}

TEST(RewardTest, PerturbedStateMatchesHandComputedValues) {
  const BodyState ref = MakeState();
  BodyState robot = ref;
  const int a = AnchorIndex();
  // Whole robot 0.1 m higher: the relative reference keeps the reference heights, so every
  // body is 0.1 m off -> body_pos = exp(-0.01 / 0.3^2).
  // A horizontal shift of the whole robot is no error (the reference follows the anchor).
  for (int b = 0; b < sim::kNumTracked; ++b) {
    robot.pos[b][0] += 0.7;
    robot.pos[b][2] += 0.1;
    // Velocities 0.5 m/s and 1 rad/s off on one axis: exp(-0.25 / 1), exp(-1 / 3.14^2).
    robot.lin_vel[b][1] += 0.5;
    robot.ang_vel[b][0] += 1.0;
  }
  // Anchor tilted by 0.2 rad about x: anchor_ori = exp(-0.04 / 0.16); the other bodies keep
  // their orientation, but the relative reference is rotated by the anchor's yaw change
  // (zero for a roll), so only the anchor contributes to body_ori: exp(-(0.04 / 14) / 0.16).
  const double th = 0.2;
  const double roll[4] = {std::cos(th / 2), std::sin(th / 2), 0, 0};
  double q[4];
  mju_mulQuat(q, ref.quat[a].data(), roll);
  for (int k = 0; k < 4; ++k) robot.quat[a][k] = q[k];
  Inputs x;
  x.action.fill(0.1);  // action rate: 29 * 0.1^2
  x.q[3] = 1.05;       // 0.05 above the soft upper limit
  x.q[4] = -1.2;       // 0.2 below the soft lower limit
  RewardInputs in = x.Make(&robot, &ref);
  in.undesired_contacts = 2;
  in.feet_slip = 0.3;
  double terms[kNumRewardTerms];
  ComputeRewardTerms(in, Defaults(), terms);
  EXPECT_NEAR(terms[kAnchorOrientation], std::exp(-0.04 / 0.16), 1e-9);
  EXPECT_NEAR(terms[kBodyPosition], std::exp(-0.01 / 0.09), 1e-9);
  EXPECT_NEAR(terms[kBodyOrientation], std::exp(-(0.04 / 14) / 0.16), 1e-9);
  EXPECT_NEAR(terms[kBodyLinearVelocity], std::exp(-0.25), 1e-9);
  EXPECT_NEAR(terms[kBodyAngularVelocity], std::exp(-1.0 / (3.14 * 3.14)), 1e-9);
  EXPECT_NEAR(terms[kActionRate], 29 * 0.01, 1e-12);
  EXPECT_NEAR(terms[kJointLimit], 0.25, 1e-12);
  EXPECT_DOUBLE_EQ(terms[kUndesiredContacts], 2);
  EXPECT_DOUBLE_EQ(terms[kFeetSlip], 0.3);
  const double expected = 0.5 * terms[0] + terms[1] + terms[2] + terms[3] + terms[4] - 0.1 * 0.29 -
                          10 * 0.25 - 0.1 * 2 - 0.1 * 0.3;
  config::RewardConfig unscaled = Defaults();
  unscaled.set_scale_by_step_dt(false);
  EXPECT_NEAR(WeightedReward(terms, unscaled, 0.02), expected, 1e-12);
}

TEST(RewardTest, YawedRobotTracksTheRotatedReference) {
  // The robot turned by 90 degrees about z around its anchor is on the relative reference.
  const BodyState ref = MakeState();
  const int a = AnchorIndex();
  BodyState robot = ref;
  const double yaw[4] = {std::cos(M_PI / 4), 0, 0, std::sin(M_PI / 4)};
  for (int b = 0; b < sim::kNumTracked; ++b) {
    double d[3] = {ref.pos[b][0] - ref.pos[a][0], ref.pos[b][1] - ref.pos[a][1],
                   ref.pos[b][2] - ref.pos[a][2]},
           r[3];
    mju_rotVecQuat(r, d, yaw);
    for (int k = 0; k < 3; ++k) robot.pos[b][k] = ref.pos[a][k] + r[k];
    mju_mulQuat(robot.quat[b].data(), yaw, ref.quat[b].data());
  }
  Inputs x;
  double terms[kNumRewardTerms];
  RewardInputs in = x.Make(&robot, &ref);
  ComputeRewardTerms(in, Defaults(), terms);
  EXPECT_NEAR(terms[kBodyPosition], 1.0, 1e-12);
  EXPECT_NEAR(terms[kBodyOrientation], 1.0, 1e-12);
  EXPECT_NEAR(terms[kAnchorOrientation], std::exp(-(M_PI / 2) * (M_PI / 2) / 0.16), 1e-9);
}

TEST(RewardTest, RobotPlacedOnTheReferenceInTheSimulator) {
  auto env = testing::MakeEnv(testing::DefaultOptions(1, false));
  ASSERT_NE(env, nullptr);
  env->ResetEnvTo(0, testing::ClipOf("arm_swing"), 40);
  BodyState robot, ref;
  env->RobotBodies(0, &robot);
  env->ReferenceBodies(0, env->frame(0), &ref);
  Inputs x;
  double terms[kNumRewardTerms];
  RewardInputs in = x.Make(&robot, &ref);
  ComputeRewardTerms(in, Defaults(), terms);
  // Kinematics of the stored reference agree with the simulator's (float storage).
  EXPECT_GT(terms[kAnchorOrientation], 0.9999);
  EXPECT_GT(terms[kBodyPosition], 0.9999);
  EXPECT_GT(terms[kBodyOrientation], 0.9999);
  // Velocities: the reference's are finite differences, the robot's are exact.
  EXPECT_GT(terms[kBodyLinearVelocity], 0.99);
  EXPECT_GT(terms[kBodyAngularVelocity], 0.99);
}

}  // namespace
}  // namespace rgmt::env
