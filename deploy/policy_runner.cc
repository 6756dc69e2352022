#include "deploy/policy_runner.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "common/env/env.h"
#include "common/env/layout.h"
#include "common/env/observation.h"
#include "common/metrics/metrics.h"
#include "common/sim/model.h"
#include "common/util/log.h"

namespace rgmt::deploy {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - (p > 0 ? 1 : 0));
  return v[i];
}

std::string F(const char* fmt, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}

// Tracked bodies' world positions (14 x 3) of the state in `d` (after mj_kinematics).
void TrackedPositions(const mjData* d, const std::array<int, sim::kNumTracked>& ids, std::vector<double>* out) {
  out->resize(3 * sim::kNumTracked);
  for (int b = 0; b < sim::kNumTracked; ++b) {
    for (int c = 0; c < 3; ++c) (*out)[3 * b + c] = d->xpos[3 * ids[b] + c];
  }
}

void SetQpos(const RefFrame& f, double* qpos) {
  for (int c = 0; c < 3; ++c) qpos[c] = f.root_pos[c];
  for (int c = 0; c < 4; ++c) qpos[3 + c] = f.root_quat[c];
  for (int j = 0; j < sim::kNumJoints; ++j) qpos[7 + j] = f.joints[j];
}

}  // namespace

std::string RunnerReport::Table() const {
  std::string s;
  s += "steps            " + std::to_string(steps) + " (" + F("%.2f", seconds) + " s of reference)\n";
  s += "result           " + std::string(success ? "success" : fell ? "fell at " + F("%.2f", fell_at_s) + " s" : "stopped") + "\n";
  s += "MPJPE            " + F("%.1f", mpjpe_mm) + " mm   d_vel " + F("%.2f", dvel_mm) + " mm/frame   d_acc " +
       F("%.2f", dacc_mm) + " mm/frame^2\n";
  s += "latency (obs+nn) p50 " + F("%.3f", latency_p50_ms) + " ms   p99 " + F("%.3f", latency_p99_ms) + " ms   max " +
       F("%.3f", latency_max_ms) + " ms\n";
  s += "safety           overruns " + std::to_string(overruns) + ", watchdog " + (watchdog_tripped ? "TRIPPED" : "ok") +
       (diverged ? ", simulation DIVERGED" : "") +
       ", clamped targets " + std::to_string(clamped_targets) + "\n";
  s += "stream           received " + std::to_string(stream.received) + ", duplicates " +
       std::to_string(stream.duplicates) + ", out of order " + std::to_string(stream.out_of_order) + ", late " +
       std::to_string(stream.late) + ", gaps " + std::to_string(stream.gaps) + ", malformed " +
       std::to_string(stream.malformed) + ", restarts " + std::to_string(stream.restarts) + ", stalls " +
       std::to_string(stream.stalls) + ", resyncs " + std::to_string(stream.resyncs) + ", final fade " +
       F("%.2f", final_fade) + "\n";
  return s;
}

std::string RunnerReport::Json() const {
  std::string s = "{";
  auto num = [&](const char* k, double v, bool last = false) {
    s += '"';
    s += k;
    s += "\": ";
    s += F("%.6g", v);
    if (!last) s += ", ";
  };
  num("steps", static_cast<double>(steps));
  num("seconds", seconds);
  s += std::string("\"fell\": ") + (fell ? "true" : "false") + ", ";
  num("fell_at_s", fell_at_s);
  s += std::string("\"success\": ") + (success ? "true" : "false") + ", ";
  num("mpjpe_mm", mpjpe_mm);
  num("dvel_mm", dvel_mm);
  num("dacc_mm", dacc_mm);
  num("latency_p50_ms", latency_p50_ms);
  num("latency_p99_ms", latency_p99_ms);
  num("latency_max_ms", latency_max_ms);
  num("overruns", static_cast<double>(overruns));
  s += std::string("\"watchdog_tripped\": ") + (watchdog_tripped ? "true" : "false") + ", ";
  num("clamped_targets", static_cast<double>(clamped_targets));
  s += std::string("\"diverged\": ") + (diverged ? "true" : "false") + ", ";
  num("stream_received", static_cast<double>(stream.received));
  num("stream_duplicates", static_cast<double>(stream.duplicates));
  num("stream_out_of_order", static_cast<double>(stream.out_of_order));
  num("stream_late", static_cast<double>(stream.late));
  num("stream_gaps", static_cast<double>(stream.gaps));
  num("stream_malformed", static_cast<double>(stream.malformed));
  num("stream_restarts", static_cast<double>(stream.restarts));
  num("stream_stalls", static_cast<double>(stream.stalls));
  num("stream_resyncs", static_cast<double>(stream.resyncs));
  num("final_fade", final_fade, true);
  return s + "}";
}

Status CheckPolicyFits(const nn::Policy& policy, const config::RunConfig& cfg, const std::string& source) {
  const nn::PolicyIo& io = policy.io();
  const int H = cfg.env().observation().history_length(), T = 2 * cfg.env().observation().ref_half_window() + 1;
  if (io.history_length != H || io.ref_tokens != T || io.prop_dim != env::kPropDim ||
      io.action_dim != env::kActionDim || io.ref_dim != env::kTokenDim) {
    return InvalidArgumentError(source + ": the policy takes history " + std::to_string(io.history_length) + " x " +
                                std::to_string(io.prop_dim) + ", " + std::to_string(io.ref_tokens) + " reference tokens x " +
                                std::to_string(io.ref_dim) + ", " + std::to_string(io.action_dim) +
                                " actions; this runner's model and config give history " + std::to_string(H) + " x " +
                                std::to_string(env::kPropDim) + ", " + std::to_string(T) + " tokens x " +
                                std::to_string(env::kTokenDim) + ", " + std::to_string(env::kActionDim) +
                                " joints (pass the --config the policy was trained with)");
  }
  return OkStatus();
}

StatusOr<RunnerReport> RunPolicy(const RunnerOptions& o, const nn::Policy& policy_in, ReferenceBuffer* ref,
                                 const PollFn& poll) {
  const config::RunConfig& cfg = o.config;
  RGMT_RETURN_IF_ERROR(CheckPolicyFits(policy_in, cfg, "policy"));
  const config::ControlConfig& control = cfg.env().control();
  const double dt = control.physics_dt_s() * control.decimation();
  RGMT_ASSIGN_OR_RETURN(sim::ModelPtr model, sim::LoadG1Model());
  mjModel* m = model.get();
  m->opt.timestep = control.physics_dt_s();
  sim::DataPtr robot = sim::MakeData(m), scratch = sim::MakeData(m);
  mjData* d = robot.get();
  const env::PdGains gains = env::PdGains::FromConfig(control);
  const std::array<int, sim::kNumTracked> tracked = sim::TrackedBodyIds(m);
  const env::ObsLayout layout{cfg.env().observation().history_length(), cfg.env().observation().ref_half_window()};
  const int L = layout.half_window;
  nn::Policy policy(policy_in.config(), policy_in.io(), 0);
  policy.params() = policy_in.params();
  policy.ReserveInference(1);

  // Wait for the reference.
  const auto t_start = Clock::now();
  while (!ref->ready()) {
    if (o.stop != nullptr && o.stop->load()) return CancelledError("stopped before the reference started");
    poll(ref, Seconds(t_start, Clock::now()));
    if (Seconds(t_start, Clock::now()) > o.start_timeout_s) {
      return UnavailableError("no reference: the stream did not start within " + F("%.0f", o.start_timeout_s) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ref->Step(Seconds(t_start, Clock::now()));  // starts playback

  // The robot starts on the reference.
  {
    const RefSample s0 = ref->At(0);
    env::ResetDynamicState(m, d);
    SetQpos(s0.frame, d->qpos);
    double inv[4], q[4] = {s0.frame.root_quat[0], s0.frame.root_quat[1], s0.frame.root_quat[2], s0.frame.root_quat[3]};
    mju_negQuat(inv, q);
    for (int c = 0; c < 3; ++c) d->qvel[c] = s0.lin_vel[c];
    mju_rotVecQuat(d->qvel + 3, s0.ang_vel.data(), inv);  // body-frame angular velocity
    mj_forward(m, d);
  }
  env::ObservationHistory hist(layout.history);
  std::vector<float> prop(env::kPropDim);
  env::ComputeProp(d, nullptr, prop.data());
  hist.Reset(prop.data());

  Eigen::MatrixXf obs(layout.actor_dim(), 1), mean(env::kActionDim, 1);
  std::array<double, sim::kNumJoints> q_tar{}, lo{}, hi{};
  for (int j = 0; j < sim::kNumJoints; ++j) {
    lo[j] = m->jnt_range[2 * (j + 1)];
    hi[j] = m->jnt_range[2 * (j + 1) + 1];
    q_tar[j] = d->qpos[7 + j];
  }
  metrics::RolloutTracker tracker(sim::kNumTracked);
  std::vector<double> robot_pos, ref_pos, latencies;
  RunnerReport rep;
  int overrun_streak = 0;
  const int watchdog_limit = cfg.deploy().watchdog_overruns();
  const double clip_a = control.action_clip();
  const double fail_h = cfg.eval().failure_height_threshold_m();
  const auto wall0 = Clock::now();
  double last_progress = 0;
  std::array<float, env::kActionDim> action{};

  for (int64_t k = 0;; ++k) {
    if (o.stop != nullptr && o.stop->load()) break;
    if (ref->finished()) break;
    if (o.duration_s > 0 && k * dt >= o.duration_s) break;
    const auto t0 = Clock::now();
    const double now = Seconds(t_start, t0);
    if (k > 0) {
      poll(ref, now);
      ref->Step(now);
      if (ref->finished()) break;
    }
    // Observation (the actor's layout, deployable inputs only) and inference.
    float* x = obs.col(0).data();
    hist.Write(x + layout.prop_history_offset());
    for (int t = -L; t <= L; ++t) {
      const RefSample s = ref->At(t);
      double quat[4] = {s.frame.root_quat[0], s.frame.root_quat[1], s.frame.root_quat[2], s.frame.root_quat[3]};
      env::ComputeRefToken(quat, s.lin_vel.data(), s.ang_vel.data(), s.frame.joints.data(),
                           x + layout.ref_offset() + (t + L) * env::kTokenDim);
    }
    policy.ForwardInference(obs, mean);
    while (o.added_latency_s > 0 && Seconds(t0, Clock::now()) < o.added_latency_s) {
    }
    const double latency = Seconds(t0, Clock::now());
    latencies.push_back(latency * 1e3);
    if (latency > dt) {
      ++rep.overruns;
      if (++overrun_streak >= watchdog_limit && !rep.watchdog_tripped) {
        rep.watchdog_tripped = true;
        RGMT_LOG(WARNING) << "deploy: watchdog: obs + inference overran the " << dt * 1e3 << " ms period "
                          << overrun_streak << " steps in a row; no new targets from now on";
      }
    } else {
      overrun_streak = 0;
    }
    // Joint targets q_ref + s a, clamped to the joint ranges; a tripped watchdog holds them.
    const RefSample now_ref = ref->At(0);
    if (!rep.watchdog_tripped) {
      for (int j = 0; j < sim::kNumJoints; ++j) {
        const double a = clip_a > 0 ? std::clamp<double>(mean(j, 0), -clip_a, clip_a) : mean(j, 0);
        action[j] = static_cast<float>(a);
        const double target = now_ref.frame.joints[j] + gains.action_scale[j] * a;
        q_tar[j] = std::clamp(target, lo[j], hi[j]);
        rep.clamped_targets += q_tar[j] != target;
      }
    }
    // The robot: its PD at the physics rate for one policy period.
    for (int sub = 0; sub < control.decimation(); ++sub) {
      for (int j = 0; j < sim::kNumJoints; ++j) {
        const double tau = gains.kp[j] * (q_tar[j] - d->qpos[7 + j]) - gains.kd[j] * d->qvel[6 + j];
        d->ctrl[j] = std::clamp(tau, -gains.effort[j], gains.effort[j]);
      }
      mj_step(m, d);
    }
    // MuJoCo resets the data on a bad qpos / qvel / qacc / ctrl and counts a warning.
    bool finite = d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
                      d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADCTRL].number ==
                  0;
    for (int i = 0; i < m->nq && finite; ++i) finite = std::isfinite(d->qpos[i]);
    if (!finite) {
      rep.diverged = true;
      if (!rep.fell) rep.fell_at_s = (k + 1) * dt;
      rep.fell = true;
      ++rep.steps;
      RGMT_LOG(WARNING) << "deploy: the simulation diverged at " << (k + 1) * dt << " s; stopping";
      break;
    }
    mj_kinematics(m, d);
    env::ComputeProp(d, nullptr, prop.data());
    hist.Push(prop.data(), action.data());
    ++rep.steps;

    // Tracking against the reference of the next frame (where the step should have led).
    const RefSample next = ref->At(1);
    if (!rep.fell) {
      SetQpos(next.frame, scratch->qpos);
      mj_kinematics(m, scratch.get());
      TrackedPositions(d, tracked, &robot_pos);
      TrackedPositions(scratch.get(), tracked, &ref_pos);
      tracker.AddFrame(robot_pos, ref_pos);
      if (std::abs(d->qpos[2] - next.frame.root_pos[2]) > fail_h) {
        rep.fell = true;
        rep.fell_at_s = (k + 1) * dt;
        RGMT_LOG(INFO) << "deploy: fell at " << rep.fell_at_s << " s (root height " << d->qpos[2] << " m, reference "
                       << next.frame.root_pos[2] << " m)";
      }
    }
    if (o.progress && (k + 1) * dt - last_progress >= 1.0) {
      last_progress = (k + 1) * dt;
      o.progress(F("%.1f", last_progress) + " s | MPJPE " + F("%.1f", tracker.frames() ? tracker.Finish(false).mpjpe_mm : 0) +
                 " mm | latency p50 " + F("%.2f", Percentile(latencies, 0.5)) + " ms | " +
                 (rep.fell ? "FELL" : "tracking") + (ref->stalled() ? " | stream stalled, fade " + F("%.2f", ref->fade()) : ""));
    }
    if (o.realtime) std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<Clock::duration>(
                                                              std::chrono::duration<double>((k + 1) * dt)));
  }
  rep.seconds = rep.steps * dt;
  const metrics::RolloutMetrics mm = tracker.Finish(!rep.fell);
  rep.success = !rep.fell && rep.steps > 0;
  rep.mpjpe_mm = mm.mpjpe_mm;
  rep.dvel_mm = mm.dvel_mm;
  rep.dacc_mm = mm.dacc_mm;
  rep.latency_p50_ms = Percentile(latencies, 0.5);
  rep.latency_p99_ms = Percentile(latencies, 0.99);
  rep.latency_max_ms = latencies.empty() ? 0 : *std::max_element(latencies.begin(), latencies.end());
  rep.stream = ref->counters();
  rep.final_fade = ref->fade();
  return rep;
}

}  // namespace rgmt::deploy
