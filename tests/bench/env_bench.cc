// Policy steps per second per core of the batched environment (zero actions, the full
// observation / reward / termination / reset pipeline) against bare mj_step calls on the
// same model with the same substeps and the same PD, in one run; prints the ratio.
//   build/bench/env_bench [--envs 16] [--steps 2000] [--config FILE] [--set env.control.physics_dt_s=0.005 ...]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <random>

#include "common/config/config.h"
#include "common/env/env.h"
#include "common/motion/library.h"
#include "common/util/flags.h"
#include "tests/bench/env_setup.h"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rgmt;
  int64_t envs = 16, steps = 2000;
  bool randomize = true;
  FlagParser flags("env_bench [--envs N] [--steps N]", "Batched environment vs bare mj_step.");
  flags.AddInt("envs", &envs, "environments in the batch");
  flags.AddInt("steps", &steps, "policy steps to time");
  flags.AddBool("randomize", &randomize, "domain randomization on");
  std::vector<std::string> sets;
  std::string config_path;
  flags.AddString("config", &config_path, "run config (default: the paper's)");
  flags.AddRepeated("set", &sets,
                    "override one config field (e.g. env.control.physics_dt_s=0.005)");
  if (Status s = flags.Parse({argv + 1, argv + argc}); !s.ok() || flags.help_requested()) {
    std::cerr << (s.ok() ? flags.Help() : s.message() + "\n");
    return s.ok() ? 0 : 2;
  }
  const bench::EnvSetup setup = bench::LoadEnvSetup(sets, config_path);
  if (setup.exit_code != 0) return setup.exit_code;
  const config::RunConfig* cfg = &setup.config;
  const auto& library = setup.library;
  env::EnvOptions o;
  o.env = cfg->env();
  o.env.mutable_randomization()->set_enabled(randomize);
  o.sampling = cfg->sampling();
  o.num_envs = static_cast<int>(envs);
  auto clips = motion::AllClips(*library);
  auto batched = env::BatchedEnv::Create(o, library, clips, clips).value();
  const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(env::kActionDim, envs);
  int64_t episodes = 0;
  for (int t = 0; t < 50; ++t) batched->Step(zero);
  // The two loops alternate in rounds so that a change of machine load hits both alike.
  const int64_t rounds = 10, per_round = std::max<int64_t>(1, steps / rounds);
  double pipeline_s = 0;
  auto run_pipeline = [&] {
    const auto t0 = Clock::now();
    for (int64_t t = 0; t < per_round; ++t) {
      batched->Step(zero);
      episodes += static_cast<int64_t>(batched->result().finished.size());
    }
    pipeline_s += Seconds(t0, Clock::now());
  };

  // Bare: the same models and start states, the same reference PD targets and the same
  // failure resets, with nothing but mj_step around them (no observations, rewards, DR).
  const env::PdGains gains = env::PdGains::FromConfig(o.env.control());
  const int decimation = o.env.control().decimation();
  struct Bare {
    sim::ModelPtr m;
    sim::DataPtr d;
    int clip = 0, frame = 0;
  };
  std::vector<Bare> bare(envs);
  std::vector<motion::MotionView> views;
  for (const motion::Motion& mo : library->motions()) views.emplace_back(mo);
  std::mt19937_64 rng(1);
  auto reset = [&](Bare& b) {
    b.clip = static_cast<int>(rng() % clips.size());
    b.frame = static_cast<int>(rng() % (clips[b.clip].num_frames - 1));
    const motion::MotionView& v = views[clips[b.clip].motion];
    env::ResetDynamicState(b.m.get(), b.d.get());
    v.Qpos(clips[b.clip].start_frame + b.frame, b.d->qpos);
    v.Qvel(clips[b.clip].start_frame + b.frame, b.d->qvel);
    mj_forward(b.m.get(), b.d.get());
  };
  for (int i = 0; i < envs; ++i) {
    bare[i].m.reset(mj_copyModel(nullptr, batched->model(i)));
    bare[i].d = sim::MakeData(bare[i].m.get());
    reset(bare[i]);
  }
  int64_t bare_episodes = 0;
  double bare_s = 0;
  auto run_bare = [&] {
    const auto t0 = Clock::now();
    for (int64_t t = 0; t < per_round; ++t) {
      for (Bare& b : bare) {
        mjData* d = b.d.get();
        const motion::MotionView& v = views[clips[b.clip].motion];
        const int f = clips[b.clip].start_frame + b.frame;
        const float* q_ref = v.joint_pos(f);
        for (int k = 0; k < decimation; ++k) {
          for (int j = 0; j < sim::kNumJoints; ++j) {
            const double tau =
                gains.kp[j] * (q_ref[j] - d->qpos[7 + j]) - gains.kd[j] * d->qvel[6 + j];
            d->ctrl[j] = std::clamp(tau, -gains.effort[j], gains.effort[j]);
          }
          mj_step(b.m.get(), d);
        }
        ++b.frame;
        if (b.frame >= clips[b.clip].num_frames - 1 ||
            std::fabs(d->qpos[2] - v.root_pos(f + 1)[2]) > 0.2) {
          ++bare_episodes;
          reset(b);
        }
      }
    }
    bare_s += Seconds(t0, Clock::now());
  };
  for (int64_t r = 0; r < rounds; ++r) {
    run_pipeline();
    run_bare();
  }
  steps = rounds * per_round;
  const double pipeline_rate = envs * steps / pipeline_s;
  const double bare_rate = envs * steps / bare_s;
  std::printf("envs %lld, steps %lld, randomization %s, episodes ended %lld (bare loop %lld)\n",
              (long long)envs, (long long)steps, randomize ? "on" : "off", (long long)episodes,
              (long long)bare_episodes);
  std::printf("batched env pipeline : %9.0f policy steps/s (%.1f us/step, %d substeps)\n",
              pipeline_rate, 1e6 / pipeline_rate, decimation);
  std::printf("bare mj_step + PD    : %9.0f policy steps/s (%.1f us/step)\n", bare_rate,
              1e6 / bare_rate);
  std::printf("ratio pipeline / bare: %.3f (target >= 0.85)\n", pipeline_rate / bare_rate);
  return 0;
}
