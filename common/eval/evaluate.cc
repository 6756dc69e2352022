#include "common/eval/evaluate.h"

#include <algorithm>
#include <map>
#include <mutex>
#include <thread>

#include "common/env/env.h"

namespace rgmt::eval {
namespace {

// Rolls out jobs [begin, end) of (clip, seed) pairs, one env per job, in one BatchedEnv.
Status RunJobs(const nn::Policy& prototype, std::shared_ptr<const motion::MotionLibrary> library,
               const std::vector<motion::ClipRef>& clips, const EvalOptions& options,
               const std::vector<std::pair<int, uint64_t>>& jobs, size_t begin, size_t end,
               std::vector<RolloutResult>* results) {
  const int n = static_cast<int>(end - begin);
  if (n <= 0) return OkStatus();
  std::vector<motion::ClipRef> job_clips;
  for (size_t j = begin; j < end; ++j) job_clips.push_back(clips[jobs[j].first]);
  // One env per job, each with its own seed-derived stream; env i tracks job_clips[i].
  env::EnvOptions eo;
  eo.env = options.env;
  eo.env.mutable_randomization()->set_enabled(options.randomize);
  eo.num_envs = n;
  eo.seed = jobs[begin].second;
  // Env i is clip jobs[begin].first + i of this seed: its stream depends on (seed, clip)
  // only, whatever the blocks are.
  eo.first_env_index = jobs[begin].first;
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<env::BatchedEnv> env,
                        env::BatchedEnv::Create(eo, library, job_clips, {}));
  nn::Policy policy(prototype.config(), prototype.io(), 0);
  policy.params() = prototype.params();
  policy.ReserveInference(n);
  std::vector<metrics::RolloutTracker> trackers(n, metrics::RolloutTracker(sim::kNumTracked));
  std::vector<uint8_t> done(n, 0), success(n, 0);
  for (int i = 0; i < n; ++i) env->ResetEnvTo(i, i, 0);
  std::vector<double> robot_pos(3 * sim::kNumTracked), ref_pos(3 * sim::kNumTracked);
  auto record = [&](int i) {
    env::BodyState robot, ref;
    env->RobotBodies(i, &robot);
    env->ReferenceBodies(i, env->frame(i), &ref);
    for (int b = 0; b < sim::kNumTracked; ++b) {
      for (int k = 0; k < 3; ++k) {
        robot_pos[3 * b + k] = robot.pos[b][k];
        ref_pos[3 * b + k] = ref.pos[b][k];
      }
    }
    trackers[i].AddFrame(robot_pos, ref_pos);
    if (options.per_frame_errors)
      (*results)[begin + i].frame_mpjpe_mm.push_back(
          static_cast<float>(trackers[i].last_frame_mpjpe_mm()));
  };
  for (int i = 0; i < n; ++i) record(i);
  if (options.kinematic_replay) {
    for (int i = 0; i < n; ++i) {
      for (int f = 1; f < job_clips[i].num_frames - 1; ++f) {
        env->ResetEnvTo(i, i, f);
        record(i);
      }
      success[i] = 1;
      done[i] = 1;
    }
  }
  Eigen::MatrixXf mean(env::kActionDim, n);
  int remaining = options.kinematic_replay ? 0 : n;
  while (remaining > 0) {
    policy.ForwardInference(env->actor_obs(), mean);
    for (int i = 0; i < n; ++i) {
      if (done[i]) mean.col(i).setZero();
    }
    env->Step(mean);
    const env::StepResult& r = env->result();
    for (int i = 0; i < n; ++i) {
      if (done[i]) continue;
      if (r.failure[i] || r.timeout[i] || r.diverged[i]) {
        done[i] = 1;
        success[i] = r.timeout[i];
        --remaining;
      } else {
        record(i);
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    RolloutResult& out = (*results)[begin + i];
    out.clip = jobs[begin + i].first;
    out.seed = jobs[begin + i].second;
    out.metrics = trackers[i].Finish(success[i] != 0);
  }
  return OkStatus();
}

}  // namespace

config::EnvConfig EvalEnv(const config::RunConfig& config) {
  config::EnvConfig env = config.env();
  config::TerminationConfig* t = env.mutable_termination();
  t->set_root_height_threshold_m(config.eval().failure_height_threshold_m());
  if (!config.eval().training_terminations()) {
    t->set_anchor_orientation_check(false);
    t->set_end_effector_check(false);
  }
  return env;
}

EvalOptions EvalOptions::FromConfig(const config::RunConfig& config, int num_seeds) {
  EvalOptions o;
  o.env = EvalEnv(config);
  o.randomize = config.eval().randomization();
  const int n = num_seeds > 0 ? num_seeds : config.eval().num_seeds();
  for (int s = 0; s < n; ++s) o.seeds.push_back(static_cast<uint64_t>(s + 1));
  return o;
}

SeedSpread SummarizeOverSeeds(const std::vector<RolloutResult>& results) {
  std::map<uint64_t, std::vector<metrics::RolloutMetrics>> by_seed;
  for (const RolloutResult& r : results) by_seed[r.seed].push_back(r.metrics);
  std::vector<double> succ, mpjpe, dvel, dacc;
  SeedSpread out;
  for (const auto& [seed, rs] : by_seed) {
    const metrics::Summary s = metrics::Summarize(rs);
    succ.push_back(s.success_rate);
    mpjpe.push_back(s.mpjpe_mm);
    dvel.push_back(s.dvel_mm);
    dacc.push_back(s.dacc_mm);
    out.rollouts += s.rollouts;
  }
  out.success = metrics::MeanAndStd(succ);
  out.mpjpe = metrics::MeanAndStd(mpjpe);
  out.dvel = metrics::MeanAndStd(dvel);
  out.dacc = metrics::MeanAndStd(dacc);
  return out;
}

StatusOr<std::vector<RolloutResult>> EvaluateClips(
    const nn::Policy& policy, std::shared_ptr<const motion::MotionLibrary> library,
    const std::vector<motion::ClipRef>& clips, const EvalOptions& options) {
  if (options.seeds.empty()) return InvalidArgumentError("evaluation needs at least one seed");
  for (const motion::ClipRef& c : clips) {
    if (c.num_frames < 2) {
      return InvalidArgumentError("motion " + std::to_string(c.motion) + " clip " +
                                  std::to_string(c.clip) + " has " + std::to_string(c.num_frames) +
                                  " frame(s); rollouts need >= 2");
    }
  }
  // Jobs grouped by seed so that one BatchedEnv (one seed) runs a contiguous block.
  std::vector<std::pair<int, uint64_t>> jobs;
  for (uint64_t seed : options.seeds) {
    for (int c = 0; c < static_cast<int>(clips.size()); ++c) jobs.emplace_back(c, seed);
  }
  std::vector<RolloutResult> results(jobs.size());
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  const int threads = std::max(1, options.threads > 0 ? options.threads : hw);
  // Blocks never span two seeds, so each env's stream depends only on (seed, position).
  std::vector<std::pair<size_t, size_t>> blocks;
  const size_t per_seed = clips.size();
  const size_t chunks_per_seed = std::max<size_t>(
      1, (static_cast<size_t>(threads) + options.seeds.size() - 1) / options.seeds.size());
  const size_t chunk = std::max<size_t>(1, (per_seed + chunks_per_seed - 1) / chunks_per_seed);
  for (size_t s = 0; s < options.seeds.size(); ++s) {
    for (size_t b = 0; b < per_seed; b += chunk)
      blocks.emplace_back(s * per_seed + b, s * per_seed + std::min(per_seed, b + chunk));
  }
  std::vector<Status> status(blocks.size());
  size_t next = 0;
  std::mutex mu;
  auto work = [&] {
    while (true) {
      size_t b;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (next >= blocks.size()) return;
        b = next++;
      }
      status[b] = RunJobs(policy, library, clips, options, jobs, blocks[b].first, blocks[b].second,
                          &results);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::min<int>(threads, static_cast<int>(blocks.size())); ++t)
    pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
  for (const Status& s : status) RGMT_RETURN_IF_ERROR(s);
  // Clip-major order.
  std::stable_sort(results.begin(), results.end(),
                   [](const RolloutResult& a, const RolloutResult& b) { return a.clip < b.clip; });
  return results;
}

}  // namespace rgmt::eval
