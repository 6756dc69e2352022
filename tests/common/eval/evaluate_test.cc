#include "common/eval/evaluate.h"

#include <gtest/gtest.h>

#include "common/config/config.h"
#include "common/motion/library.h"
#include "common/nn/policy.h"

namespace rgmt::eval {
namespace {

struct EvalFixture {
  std::shared_ptr<const motion::MotionLibrary> library;
  std::vector<motion::ClipRef> clips;
  std::unique_ptr<nn::Policy> policy;
  config::RunConfig cfg;
};

EvalFixture Make() {
  EvalFixture s;
  s.cfg = *config::LoadRunConfig(std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto");
  s.library = std::make_shared<const motion::MotionLibrary>(
      motion::LoadConfiguredLibrary(s.cfg.motions()).value());
  s.clips = motion::AllClips(*s.library);
  nn::PolicyIo io;
  s.policy = nn::Policy::Create(s.cfg.policy(), io, 3).value();
  return s;
}

TEST(EvaluateTest, KinematicReplayScoresFullSuccessAndZeroError) {
  EvalFixture s = Make();
  EvalOptions o;
  o.env = s.cfg.env();
  o.seeds = {1, 2};
  o.kinematic_replay = true;
  o.per_frame_errors = true;
  auto results = EvaluateClips(*s.policy, s.library, s.clips, o);
  ASSERT_TRUE(results.ok()) << results.status().message();
  ASSERT_EQ(results->size(), 2 * s.clips.size());
  for (const RolloutResult& r : *results) {
    EXPECT_TRUE(r.metrics.success);
    EXPECT_EQ(r.metrics.frames, s.clips[r.clip].num_frames - 1);
    EXPECT_LT(r.metrics.mpjpe_mm, 1e-3);  // float storage of the reference kinematics
    EXPECT_LT(r.metrics.dvel_mm, 1e-3);
    EXPECT_LT(r.metrics.dacc_mm, 1e-3);
    EXPECT_EQ(r.frame_mpjpe_mm.size(), static_cast<size_t>(r.metrics.frames));
  }
}

TEST(EvaluateTest, PolicyRolloutsAreDeterministicAndOrdered) {
  EvalFixture s = Make();
  EvalOptions o;
  o.env = s.cfg.env();
  o.seeds = {5, 6};
  o.randomize = true;
  o.threads = 1;
  auto a = EvaluateClips(*s.policy, s.library, s.clips, o);
  o.threads = 2;
  auto b = EvaluateClips(*s.policy, s.library, s.clips, o);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->size(), b->size());
  for (size_t i = 0; i < a->size(); ++i) {
    EXPECT_EQ((*a)[i].clip, (*b)[i].clip);
    EXPECT_EQ((*a)[i].seed, (*b)[i].seed);
    EXPECT_EQ((*a)[i].metrics.frames, (*b)[i].metrics.frames);
    EXPECT_EQ((*a)[i].metrics.mpjpe_mm, (*b)[i].metrics.mpjpe_mm);
    if (i > 0) {
      EXPECT_LE((*a)[i - 1].clip, (*a)[i].clip);
    }
  }
  // An untrained policy falls: rollouts end by failure before the clip ends.
  int failures = 0;
  for (const RolloutResult& r : *a) failures += !r.metrics.success;
  EXPECT_GT(failures, 0);
}

TEST(EvaluateTest, RolloutsFailOnThePapersRuleAloneWhateverTheTrainingTerminations) {
  // A training config whose extra terminations end every episode at once (any anchor tilt,
  // any end-effector height error) and whose root-height threshold differs from eval's.
  EvalFixture s = Make();
  config::TerminationConfig* t = s.cfg.mutable_env()->mutable_termination();
  t->set_anchor_orientation_check(true);
  t->set_anchor_gravity_threshold(1e-9);
  t->set_end_effector_check(true);
  t->set_end_effector_height_threshold_m(1e-9);
  t->set_root_height_threshold_m(0.05);
  s.cfg.mutable_eval()->set_failure_height_threshold_m(0.3);
  const config::EnvConfig env = EvalEnv(s.cfg);
  EXPECT_FALSE(env.termination().anchor_orientation_check());
  EXPECT_FALSE(env.termination().end_effector_check());
  EXPECT_DOUBLE_EQ(env.termination().root_height_threshold_m(), 0.3);
  const std::vector<motion::ClipRef> first = {s.clips[0]};
  // Under the paper's rule the untrained policy stays up ~1.3 s from frame 0 (survival_bench);
  // under the training terminations it fails within the first steps.
  auto frames = [&](const config::RunConfig& cfg) {
    auto r = EvaluateClips(*s.policy, s.library, first, EvalOptions::FromConfig(cfg, 1));
    EXPECT_TRUE(r.ok()) << r.status().message();
    return r.ok() ? (*r)[0].metrics.frames : -1;
  };
  EXPECT_GT(frames(s.cfg), 20);
  s.cfg.mutable_eval()->set_training_terminations(true);
  EXPECT_TRUE(EvalEnv(s.cfg).termination().end_effector_check());
  EXPECT_LT(frames(s.cfg), 10);
}

TEST(EvaluateTest, RefusesNoSeeds) {
  EvalFixture s = Make();
  EvalOptions o;
  o.env = s.cfg.env();
  EXPECT_EQ(EvaluateClips(*s.policy, s.library, s.clips, o).status().message(),
            "evaluation needs at least one seed");
}

}  // namespace
}  // namespace rgmt::eval
