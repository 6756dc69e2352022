// "The G1 learns": the real trainer (TrainInProcess: coordinator, learner and one actor as
// threads over the in-memory bus, the same services as `rgmt train`) trains the small
// config's regime (deploy/configs/small.textproto, docs/training.md) on the shipped stand
// clip for kUpdates updates with a fixed seed; then the paper's evaluation rolls the last
// checkpoint out from frame 0 without randomisation. The robot must stay up at least twice
// as long as with a zero residual (PD on the reference alone), measured here on the same
// clip and physics.
//
// Not flaky under load: one sync actor makes the run deterministic (the same bits for any
// thread count and machine load, tested by RuntimeTest), so load only changes how long it
// takes: about 5 minutes on an idle 2-core box (1 actor x 16 envs, 1000 updates of 384
// samples). With seed 1 the policy stands through the whole 4 s clip (199 of 200 frames,
// MPJPE 41.5 mm; after 500 updates already 199 frames, 33.1 mm); the zero residual falls at
// frame 67. Seed 2 needs longer: 63 frames after 500 updates, 145 after 1000 (a resumed
// run), hence 1000. What moves the policy here is the number of KL-bounded updates.
//
// The run uses the Eigen products (runtime.gemm_backend GEMM_EIGEN): their bits are those of
// the binary's x86-64-v3 target on every machine, so CI runs this one realization wherever it
// runs. oneDNN's bits follow the CPU's instruction set, so one seed's outcome there depends on
// the CI machine: on this AVX-512 machine (2026-12-22) seeds 1, 2, 3 stood 93, 111 and 199
// frames after 1000 updates (a chaotic 4 s stand from frame 0; every seed passes 1.3x the
// zero residual, one of three passes 2x). That the oneDNN training pass computes what Eigen's
// does is GemmTest.BothBackendsGiveThePolicysTrainingPassWithinFloatError; its learning, with
// 3 training seeds, is tests/bench/learn_bench.sh (docs/training.md).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "common/config/config.h"
#include "common/env/env.h"
#include "common/eval/evaluate.h"
#include "common/motion/library.h"
#include "common/nn/network_io.h"
#include "deploy/launch/trainer.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

constexpr int64_t kUpdates = 1000;

// The shipped motion `name` alone, written to `path`.
std::shared_ptr<const motion::MotionLibrary> OneMotion(const std::string& name,
                                                       const std::string& path) {
  motion::MotionLibrary shipped = motion::LoadConfiguredLibrary(config::MotionConfig()).value();
  motion::MotionLibrary one = shipped;  // the header (schema, joint and body names)
  one.clear_motions();
  for (const motion::Motion& m : shipped.motions()) {
    if (m.name() == name) *one.add_motions() = m;
  }
  EXPECT_EQ(one.motions_size(), 1) << name;
  EXPECT_TRUE(motion::WriteLibrary(path, one).ok());
  return std::make_shared<const motion::MotionLibrary>(std::move(one));
}

// Policy steps from frame 0 of clip 0 until the evaluation's failure rule ends the episode
// (or the clip's end), with a zero residual.
int ZeroActionFrames(const eval::EvalOptions& eo, std::shared_ptr<const motion::MotionLibrary> lib,
                     const std::vector<motion::ClipRef>& clips) {
  env::EnvOptions o;
  o.env = eo.env;
  o.env.mutable_randomization()->set_enabled(false);
  auto e = env::BatchedEnv::Create(o, lib, clips, clips).value();
  e->ResetEnvTo(0, 0, 0);
  const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(env::kActionDim, 1);
  for (int t = 1; t < clips[0].num_frames; ++t) {
    e->Step(zero);
    if (!e->result().finished.empty()) return t;
  }
  return clips[0].num_frames - 1;
}

TEST(G1LearnsTest, StandsFromFrameZeroTwiceAsLongAsAZeroResidual) {
  testing::TempDir dir;
  auto lib = OneMotion("stand", dir.File("stand.motionlib"));
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(
      std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto",
      {"runtime.num_actors=1", "motions.library=" + dir.File("stand.motionlib"),
       "eval.every_updates=0", "runtime.checkpoint_every=1000", "runtime.gemm_backend=GEMM_EIGEN"});
  ASSERT_TRUE(cfg.ok()) << cfg.status().message();
  TrainOptions o;
  o.config = *cfg;
  o.run_dir = dir.File("run");
  o.iterations = kUpdates;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(TrainInProcess(o).ok());
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  StatusOr<std::unique_ptr<nn::Policy>> policy = nn::LoadPolicy(LatestCheckpointPath(o.run_dir));
  ASSERT_TRUE(policy.ok()) << policy.status().message();
  const std::vector<motion::ClipRef> clips = motion::AllClips(*lib);
  ASSERT_EQ(clips.size(), 1u);
  eval::EvalOptions eo = eval::EvalOptions::FromConfig(*cfg, 1);
  eo.randomize = false;
  eo.threads = 1;
  StatusOr<std::vector<eval::RolloutResult>> r = eval::EvaluateClips(**policy, lib, clips, eo);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const int trained = (*r)[0].metrics.frames;
  const int zero = ZeroActionFrames(eo, lib, clips);
  std::printf(
      "stand from frame 0: trained policy %d frames (success %d, MPJPE %.1f mm), zero residual %d "
      "frames, "
      "of %d; %lld updates in %.0f s\n",
      trained, (*r)[0].metrics.success ? 1 : 0, (*r)[0].metrics.mpjpe_mm, zero, clips[0].num_frames,
      static_cast<long long>(kUpdates), train_s);
  EXPECT_GT(zero, 40);  // the zero residual falls after about 1.4 s (68 frames)
  EXPECT_GE(trained, std::min(2 * zero, clips[0].num_frames - 1));
}

}  // namespace
}  // namespace rgmt::deploy
