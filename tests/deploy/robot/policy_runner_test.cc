#include "deploy/robot/policy_runner.h"

#include <gtest/gtest.h>

#include "common/config/config.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"

namespace rgmt::deploy {
namespace {

config::RunConfig Small(const std::vector<std::string>& sets = {}) {
  return config::LoadRunConfig(std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto",
                               sets)
      .value();
}

std::unique_ptr<nn::Policy> FreshPolicy(const config::RunConfig& cfg) {
  nn::PolicyIo io;
  io.history_length = cfg.env().observation().history_length();
  io.ref_tokens = 2 * cfg.env().observation().ref_half_window() + 1;
  return nn::Policy::Create(cfg.policy(), io, 7).value();
}

// The shipped "stand" motion (200 frames at 50 Hz) into a fixed-reference buffer.
ReferenceBuffer StandReference(int* frames) {
  const config::RunConfig cfg = Small();
  static const motion::MotionLibrary lib = motion::LoadConfiguredLibrary(cfg.motions()).value();
  int index = 0;
  for (int m = 0; m < lib.motions_size(); ++m) {
    if (lib.motions(m).name() == "stand") index = m;
  }
  const motion::MotionView view(lib.motions(index));
  ReferenceBuffer b(ReferenceOptions{}, false);
  double q[sim::kNq];
  for (int i = 0; i < view.num_frames(); ++i) {
    view.Qpos(i, q);
    RefFrame f;
    f.t = i * 0.02;
    for (int c = 0; c < 3; ++c) f.root_pos[c] = q[c];
    for (int c = 0; c < 4; ++c) f.root_quat[c] = q[3 + c];
    for (int j = 0; j < sim::kNumJoints; ++j) f.joints[j] = q[7 + j];
    b.Add(f, static_cast<uint64_t>(i), "file", 0);
  }
  *frames = view.num_frames();
  return b;
}

TEST(PolicyRunnerTest, RunsAFixedMotionToItsEndAndMeasures) {
  const config::RunConfig cfg = Small();
  auto policy = FreshPolicy(cfg);
  int frames = 0;
  ReferenceBuffer ref = StandReference(&frames);
  RunnerOptions o;
  o.config = cfg;
  o.realtime = false;
  StatusOr<RunnerReport> r = RunPolicy(o, *policy, &ref, [](ReferenceBuffer*, double) {});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->steps, frames);
  EXPECT_NEAR(r->seconds, frames * 0.02, 1e-9);
  EXPECT_GT(r->latency_p50_ms, 0.0);
  EXPECT_LE(r->latency_p50_ms, r->latency_p99_ms);
  EXPECT_LE(r->latency_p99_ms, r->latency_max_ms);
  EXPECT_GT(r->mpjpe_mm, 0.0);
  EXPECT_EQ(r->success, !r->fell);
  EXPECT_FALSE(r->watchdog_tripped);
  EXPECT_NE(r->Json().find("\"steps\": " + std::to_string(frames)), std::string::npos) << r->Json();
  EXPECT_NE(r->Table().find("latency (obs+nn) p50"), std::string::npos);
}

TEST(PolicyRunnerTest, TargetsAreClampedToTheJointRanges) {
  const config::RunConfig cfg = Small({"env.control.action_clip=0"});
  auto policy = FreshPolicy(cfg);
  policy->params() *= 50.0f;  // wild outputs
  int frames = 0;
  ReferenceBuffer ref = StandReference(&frames);
  RunnerOptions o;
  o.config = cfg;
  o.realtime = false;
  o.duration_s = 0.5;
  StatusOr<RunnerReport> r = RunPolicy(o, *policy, &ref, [](ReferenceBuffer*, double) {});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_GT(r->clamped_targets, 0);
  // Wild targets may blow the simulation up: that ends the run as a fall, not a crash.
  EXPECT_EQ(r->steps == 25, !r->diverged);
  if (r->diverged) {
    EXPECT_TRUE(r->fell);
  }
}

TEST(PolicyRunnerTest, TheWatchdogStopsNewTargetsAfterRepeatedOverruns) {
  const config::RunConfig cfg = Small({"deploy.watchdog_overruns=3"});
  auto policy = FreshPolicy(cfg);
  int frames = 0;
  ReferenceBuffer ref = StandReference(&frames);
  RunnerOptions o;
  o.config = cfg;
  o.realtime = false;
  o.duration_s = 0.2;
  o.added_latency_s = 0.021;  // just over the 20 ms period
  StatusOr<RunnerReport> r = RunPolicy(o, *policy, &ref, [](ReferenceBuffer*, double) {});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->watchdog_tripped);
  EXPECT_EQ(r->overruns, 10);
  EXPECT_GE(r->latency_p50_ms, 21.0);
}

TEST(PolicyRunnerTest, APolicyOfAnotherObservationConfigIsRefused) {
  const config::RunConfig trained = Small({"env.observation.history_length=5"});
  auto policy = FreshPolicy(trained);
  const Status s = CheckPolicyFits(*policy, Small(), "ckpt.rgmtw");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("ckpt.rgmtw: the policy takes history 5 x 64"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("config give history 10 x 64"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace rgmt::deploy
