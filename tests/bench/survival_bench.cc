// How long the G1 survives from frame 0 of each shipped clip without a trained policy: zero
// residual (PD on the reference alone) and i.i.d. Gaussian residuals of the exploration std
// an untrained policy samples with. Answers "does exploration noise alone make the robot
// fall sooner than a zero action" and "is the physics step stable" (--physics-dt,
// --decimation) before any training is spent. Failure = the environment's termination.
//   build/bench/survival_bench [--episodes 8] [--stds 0,0.1,0.3,1] [--randomize]
//                              [--set env.control.physics_dt_s=0.005 --set ...]
#include <cmath>
#include <cstdio>
#include <iostream>
#include <random>
#include <sstream>

#include "common/config/config.h"
#include "common/env/env.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/util/flags.h"
#include "tests/bench/env_setup.h"

int main(int argc, char** argv) {
  using namespace rgmt;
  int64_t episodes = 8;
  bool randomize = false;
  std::string stds = "0,0.1,0.3,1";
  std::vector<std::string> sets;
  std::string trace;
  FlagParser flags(
      "survival_bench [--episodes N] [--stds LIST] [--randomize] [--set path=value]...",
      "Survival from frame 0 under zero and random residual actions.");
  flags.AddInt("episodes", &episodes, "episodes per clip and std");
  flags.AddString("stds", &stds, "comma-separated action noise stds (raw policy units)");
  flags.AddBool("randomize", &randomize,
                "domain randomization on (pushes, dynamics, noise, reset perturbation)");
  flags.AddRepeated("set", &sets, "override one config field");
  flags.AddString(
      "trace", &trace,
      "print env 0's root height, tilt and knee angles every 5 steps for this clip (zero action)");
  if (Status s = flags.Parse({argv + 1, argv + argc}); !s.ok() || flags.help_requested()) {
    std::cerr << (s.ok() ? flags.Help() : s.message() + "\n");
    return s.ok() ? 0 : 2;
  }
  const bench::EnvSetup setup = bench::LoadEnvSetup(sets);
  if (setup.exit_code != 0) return setup.exit_code;
  const config::RunConfig* cfg = &setup.config;
  const auto& library = setup.library;
  const auto clips = motion::AllClips(*library);
  env::EnvOptions o;
  o.env = cfg->env();
  o.env.mutable_randomization()->set_enabled(randomize);
  o.sampling = cfg->sampling();
  o.num_envs = static_cast<int>(episodes);
  auto env = env::BatchedEnv::Create(o, library, clips, clips).value();
  const double step_s = o.env.control().physics_dt_s() * o.env.control().decimation();
  std::printf("physics %.1f ms x %d substeps, randomization %s\n",
              1e3 * o.env.control().physics_dt_s(), o.env.control().decimation(),
              randomize ? "on" : "off");
  std::printf("%-16s %6s %10s %10s %8s\n", "clip", "std", "clip_s", "survived_s", "full_%");
  for (size_t c = 0; c < clips.size() && !trace.empty(); ++c) {
    if (library->motions(clips[c].motion).name() != trace) continue;
    env->ResetEnvTo(0, static_cast<int>(c), 0);
    const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(env::kActionDim, o.num_envs);
    std::printf("%5s %8s %8s %8s %8s %8s %8s\n", "t_s", "root_z", "ref_z", "tilt_deg", "knee_l",
                "ref_knee", "ncon");
    for (int t = 1; t < clips[c].num_frames; ++t) {
      const mjData* d = env->data(0);
      if (t % 5 == 1) {
        double up[3];
        const double z[3] = {0, 0, 1};
        mju_rotVecQuat(up, z, d->qpos + 3);
        env::BodyState ref;
        env->ReferenceBodies(0, env->frame(0), &ref);
        const motion::MotionView view(library->motions(clips[c].motion));
        const int f = clips[c].start_frame + env->frame(0);
        std::printf("%5.2f %8.3f %8.3f %8.1f %8.3f %8.3f %8d\n", t * step_s, d->qpos[2],
                    view.root_pos(f)[2], std::acos(std::min(1.0, up[2])) * 180 / M_PI,
                    d->qpos[7 + 3], view.joint_pos(f)[3], d->ncon);
      }
      env->Step(zero);
      bool ended = false;
      for (const env::EpisodeStats& s : env->result().finished) ended |= s.env == 0;
      if (ended) {
        std::printf("env 0 ended at %.2f s\n", t * step_s);
        break;
      }
    }
    return 0;
  }
  std::stringstream ss(stds);
  std::vector<double> std_list;
  for (std::string t; std::getline(ss, t, ',');) std_list.push_back(std::stod(t));
  std::mt19937_64 rng(1);
  for (size_t c = 0; c < clips.size(); ++c) {
    const int frames = clips[c].num_frames;
    for (double sd : std_list) {
      for (int e = 0; e < o.num_envs; ++e) env->ResetEnvTo(e, static_cast<int>(c), 0);
      std::vector<int> length(o.num_envs, -1);
      std::vector<uint8_t> full(o.num_envs, 0);
      std::normal_distribution<float> n(0.f, static_cast<float>(sd));
      Eigen::MatrixXf a = Eigen::MatrixXf::Zero(env::kActionDim, o.num_envs);
      for (int t = 1; t < frames; ++t) {
        if (sd > 0)
          for (int i = 0; i < a.size(); ++i) a.data()[i] = n(rng);
        env->Step(a);
        for (const env::EpisodeStats& s : env->result().finished) {
          if (length[s.env] < 0) {
            length[s.env] = s.length;
            full[s.env] = s.timed_out;
          }
        }
      }
      double mean = 0, share = 0;
      for (int e = 0; e < o.num_envs; ++e) {
        mean += (length[e] < 0 ? frames - 1 : length[e]) * step_s / o.num_envs;
        share += (full[e] || length[e] < 0) * 100.0 / o.num_envs;
      }
      std::printf("%-16s %6.2f %10.2f %10.2f %8.0f\n",
                  library->motions(clips[c].motion).name().c_str(), sd, (frames - 1) * step_s, mean,
                  share);
    }
  }
  return 0;
}
