#include "actor/rollout_worker.h"

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <vector>

#include "common/config/config.h"
#include "common/motion/library.h"
#include "common/nn/policy.h"

namespace rgmt::actor {
namespace {

constexpr char kSmall[] = RGMT_SOURCE_DIR "/deploy/configs/small.textproto";

struct SmallRun {
  config::RunConfig cfg;
  std::shared_ptr<const motion::MotionLibrary> library;
  std::vector<motion::ClipRef> clips;
  std::unique_ptr<nn::Policy> policy;
};

SmallRun Small() {
  SmallRun s;
  s.cfg = config::LoadRunConfig(kSmall, {}).value();
  s.library = std::make_shared<const motion::MotionLibrary>(
      motion::LoadConfiguredLibrary(s.cfg.motions()).value());
  for (const motion::ClipRef& c : motion::AllClips(*s.library)) {
    if (c.num_frames >= 2) s.clips.push_back(c);
  }
  nn::PolicyIo io;
  s.policy = nn::Policy::Create(s.cfg.policy(), io, 1).value();
  return s;
}

WorkerOptions Options(const SmallRun& s, int envs, int horizon, std::atomic<int64_t>* steps) {
  WorkerOptions wo;
  wo.env.env = s.cfg.env();
  wo.env.sampling = s.cfg.sampling();
  wo.env.num_envs = envs;
  wo.env.seed = s.cfg.seed();
  wo.horizon = horizon;
  wo.steps_done = steps;
  return wo;
}

// Collect fills every buffer for E x T transitions of its policy version, and counts each
// env's step in steps_done (what the actor's heartbeats carry as progress).
TEST(RolloutWorkerTest, CollectFillsAHorizonAndCountsEveryEnvStep) {
  const SmallRun s = Small();
  std::atomic<int64_t> steps{0};
  auto worker = RolloutWorker::Create(Options(s, 3, 5, &steps), s.library, s.clips, {}, *s.policy);
  ASSERT_TRUE(worker.ok()) << worker.status().ToString();
  (*worker)->SetWeights(s.policy->params(), 7);
  Trajectory t;
  (*worker)->Collect(&t);
  EXPECT_EQ(steps.load(), 15);
  EXPECT_EQ(t.num_envs, 3);
  EXPECT_EQ(t.horizon, 5);
  EXPECT_EQ(t.policy_version, 7);
  EXPECT_EQ(t.actions.cols(), 15);
  EXPECT_EQ(t.actor_obs.cols(), 15);
  EXPECT_EQ(t.reward.size(), 15);
  EXPECT_EQ(t.failure.size(), 15u);
  EXPECT_EQ(t.last_critic_obs.cols(), 3);
  EXPECT_TRUE(t.actions.allFinite());
  EXPECT_TRUE(t.reward.allFinite());
  (*worker)->Collect(&t);
  EXPECT_EQ(steps.load(), 30);
}

// Two workers of one seed and weights collect the same horizon, bit for bit (what makes a
// sync run reproducible, and a resumed one the same run).
TEST(RolloutWorkerTest, OneSeedAndWeightsGiveOneTrajectory) {
  const SmallRun s = Small();
  Trajectory a, b;
  for (Trajectory* t : {&a, &b}) {
    auto worker =
        RolloutWorker::Create(Options(s, 2, 6, nullptr), s.library, s.clips, {}, *s.policy);
    ASSERT_TRUE(worker.ok()) << worker.status().ToString();
    (*worker)->Collect(t);
    (*worker)->Collect(t);
  }
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.actor_obs, b.actor_obs);
  EXPECT_EQ(a.reward, b.reward);
  EXPECT_EQ(a.failure, b.failure);
}

}  // namespace
}  // namespace rgmt::actor
