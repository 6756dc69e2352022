#include "deploy/robot/policy_runner.h"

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

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - (p > 0 ? 1 : 0));
  return v[i];
}

std::string F(const char* fmt, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}

// Tracked bodies' world positions (14 x 3) of the state in `d` (after mj_kinematics).
void TrackedPositions(const mjData* d, const std::array<int, sim::kNumTracked>& ids,
                      std::vector<double>* out) {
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
  s += "steps            " + std::to_string(steps) + " (" + F("%.2f", seconds) +
       " s of reference)\n";
  s += "result           " +
       std::string(success ? "success"
                   : fell  ? "fell at " + F("%.2f", fell_at_s) + " s"
                           : "stopped") +
       "\n";
  s += "MPJPE            " + F("%.1f", mpjpe_mm) + " mm   d_vel " + F("%.2f", dvel_mm) +
       " mm/frame   d_acc " + F("%.2f", dacc_mm) + " mm/frame^2\n";
  s += "latency (obs+nn) p50 " + F("%.3f", latency_p50_ms) + " ms   p99 " +
       F("%.3f", latency_p99_ms) + " ms   max " + F("%.3f", latency_max_ms) + " ms\n";
  s += "safety           overruns " + std::to_string(overruns) + ", watchdog " +
       (watchdog_tripped ? "TRIPPED" : "ok") + (diverged ? ", simulation DIVERGED" : "") +
       ", clamped targets " + std::to_string(clamped_targets) + "\n";
  s += "stream           received " + std::to_string(stream.received) + ", duplicates " +
       std::to_string(stream.duplicates) + ", out of order " + std::to_string(stream.out_of_order) +
       ", late " + std::to_string(stream.late) + ", gaps " + std::to_string(stream.gaps) +
       ", malformed " + std::to_string(stream.malformed) + ", restarts " +
       std::to_string(stream.restarts) + ", stalls " + std::to_string(stream.stalls) +
       ", resyncs " + std::to_string(stream.resyncs) + ", final fade " + F("%.2f", final_fade) +
       "\n";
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

Status CheckPolicyFits(const nn::Policy& policy, const config::RunConfig& cfg,
                       const std::string& source) {
  const nn::PolicyIo& io = policy.io();
  const int H = cfg.env().observation().history_length(),
            T = 2 * cfg.env().observation().ref_half_window() + 1;
  if (io.history_length != H || io.ref_tokens != T || io.prop_dim != env::kPropDim ||
      io.action_dim != env::kActionDim || io.ref_dim != env::kTokenDim) {
    return InvalidArgumentError(
        source + ": the policy takes history " + std::to_string(io.history_length) + " x " +
        std::to_string(io.prop_dim) + ", " + std::to_string(io.ref_tokens) +
        " reference tokens x " + std::to_string(io.ref_dim) + ", " + std::to_string(io.action_dim) +
        " actions; this runner's model and config give history " + std::to_string(H) + " x " +
        std::to_string(env::kPropDim) + ", " + std::to_string(T) + " tokens x " +
        std::to_string(env::kTokenDim) + ", " + std::to_string(env::kActionDim) +
        " joints (pass the --config the policy was trained with)");
  }
  return OkStatus();
}

namespace {

// The robot loop of RunPolicy, step by step: one object per run.
class Runner {
 public:
  Runner(const RunnerOptions& o, const nn::Policy& policy_in, ReferenceBuffer* ref,
         const PollFn& poll, sim::ModelPtr model)
      : o_(o),
        cfg_(o.config),
        control_(cfg_.env().control()),
        dt_(control_.physics_dt_s() * control_.decimation()),
        model_(std::move(model)),
        m_(model_.get()),
        robot_(sim::MakeData(m_)),
        scratch_(sim::MakeData(m_)),
        d_(robot_.get()),
        gains_(env::PdGains::FromConfig(control_)),
        tracked_(sim::TrackedBodyIds(m_)),
        layout_{cfg_.env().observation().history_length(),
                cfg_.env().observation().ref_half_window()},
        policy_(policy_in.config(), policy_in.io(), 0),
        ref_(ref),
        poll_(poll),
        hist_(layout_.history),
        tracker_(sim::kNumTracked) {
    m_->opt.timestep = control_.physics_dt_s();
    policy_.params() = policy_in.params();
    policy_.ReserveInference(1);
  }

  StatusOr<RunnerReport> Run() {
    RGMT_RETURN_IF_ERROR(WaitForReference());
    StartOnReference();
    wall0_ = Clock::now();
    for (int64_t k = 0;; ++k) {
      if (o_.stop != nullptr && o_.stop->load()) break;
      if (ref_->finished()) break;
      if (o_.duration_s > 0 && k * dt_ >= o_.duration_s) break;
      const auto t0 = Clock::now();
      if (k > 0) {
        const double now = Seconds(t_start_, t0);
        poll_(ref_, now);
        ref_->Step(now);
        if (ref_->finished()) break;
      }
      ObserveAndInfer(t0);
      Watchdog(Seconds(t0, Clock::now()));
      SetTargets();
      StepPhysics();
      if (!Finite()) {
        Diverged(k);
        break;
      }
      mj_kinematics(m_, d_);
      env::ComputeProp(d_, nullptr, prop_.data());
      hist_.Push(prop_.data(), action_.data());
      ++rep_.steps;
      Track(k);
      ShowProgress(k);
      if (o_.realtime) {
        std::this_thread::sleep_until(wall0_ + std::chrono::duration_cast<Clock::duration>(
                                                   std::chrono::duration<double>((k + 1) * dt_)));
      }
    }
    return Finish();
  }

 private:
  Status WaitForReference() {
    t_start_ = Clock::now();
    while (!ref_->ready()) {
      if (o_.stop != nullptr && o_.stop->load())
        return CancelledError("stopped before the reference started");
      poll_(ref_, Seconds(t_start_, Clock::now()));
      if (Seconds(t_start_, Clock::now()) > o_.start_timeout_s) {
        return UnavailableError("no reference: the stream did not start within " +
                                F("%.0f", o_.start_timeout_s) + " s");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ref_->Step(Seconds(t_start_, Clock::now()));  // starts playback
    return OkStatus();
  }

  // The robot starts on the reference's first frame with its velocities; the history holds
  // that state; the targets are its joints.
  void StartOnReference() {
    const RefSample s0 = ref_->At(0);
    env::ResetDynamicState(m_, d_);
    SetQpos(s0.frame, d_->qpos);
    double inv[4], q[4] = {s0.frame.root_quat[0], s0.frame.root_quat[1], s0.frame.root_quat[2],
                           s0.frame.root_quat[3]};
    mju_negQuat(inv, q);
    for (int c = 0; c < 3; ++c) d_->qvel[c] = s0.lin_vel[c];
    mju_rotVecQuat(d_->qvel + 3, s0.ang_vel.data(), inv);  // body-frame angular velocity
    mj_forward(m_, d_);
    prop_.resize(env::kPropDim);
    env::ComputeProp(d_, nullptr, prop_.data());
    hist_.Reset(prop_.data());
    obs_.resize(layout_.actor_dim(), 1);
    mean_.resize(env::kActionDim, 1);
    for (int j = 0; j < sim::kNumJoints; ++j) {
      lo_[j] = m_->jnt_range[2 * (j + 1)];
      hi_[j] = m_->jnt_range[2 * (j + 1) + 1];
      q_tar_[j] = d_->qpos[7 + j];
    }
  }

  // The observation (the actor's layout, deployable inputs only) and the policy's mean; with
  // an added latency, not before t0 + o.added_latency_s.
  void ObserveAndInfer(Clock::time_point t0) {
    const int L = layout_.half_window;
    float* x = obs_.col(0).data();
    hist_.Write(x + layout_.prop_history_offset());
    for (int t = -L; t <= L; ++t) {
      const RefSample s = ref_->At(t);
      double quat[4] = {s.frame.root_quat[0], s.frame.root_quat[1], s.frame.root_quat[2],
                        s.frame.root_quat[3]};
      env::ComputeRefToken(quat, s.lin_vel.data(), s.ang_vel.data(), s.frame.joints.data(),
                           x + layout_.ref_offset() + (t + L) * env::kTokenDim);
    }
    policy_.ForwardInference(obs_, mean_);
    while (o_.added_latency_s > 0 && Seconds(t0, Clock::now()) < o_.added_latency_s) {
    }
  }

  // deploy.watchdog_overruns periods in a row over dt trip the watchdog: no new targets.
  void Watchdog(double latency) {
    latencies_.push_back(latency * 1e3);
    if (latency <= dt_) {
      overrun_streak_ = 0;
      return;
    }
    ++rep_.overruns;
    if (++overrun_streak_ >= cfg_.deploy().watchdog_overruns() && !rep_.watchdog_tripped) {
      rep_.watchdog_tripped = true;
      RGMT_LOG(WARNING) << "deploy: watchdog: obs + inference overran the " << dt_ * 1e3
                        << " ms period " << overrun_streak_
                        << " steps in a row; no new targets from now on";
    }
  }

  // Joint targets q_ref + s a, clamped to the joint ranges; a tripped watchdog holds them.
  void SetTargets() {
    if (rep_.watchdog_tripped) return;
    const RefSample now_ref = ref_->At(0);
    const double clip_a = control_.action_clip();
    for (int j = 0; j < sim::kNumJoints; ++j) {
      const double a = clip_a > 0 ? std::clamp<double>(mean_(j, 0), -clip_a, clip_a) : mean_(j, 0);
      action_[j] = static_cast<float>(a);
      const double target = now_ref.frame.joints[j] + gains_.action_scale[j] * a;
      q_tar_[j] = std::clamp(target, lo_[j], hi_[j]);
      rep_.clamped_targets += q_tar_[j] != target;
    }
  }

  // The robot: its PD at the physics rate for one policy period.
  void StepPhysics() {
    for (int sub = 0; sub < control_.decimation(); ++sub) {
      for (int j = 0; j < sim::kNumJoints; ++j) {
        const double tau =
            gains_.kp[j] * (q_tar_[j] - d_->qpos[7 + j]) - gains_.kd[j] * d_->qvel[6 + j];
        d_->ctrl[j] = std::clamp(tau, -gains_.effort[j], gains_.effort[j]);
      }
      mj_step(m_, d_);
    }
  }

  // MuJoCo resets the data on a bad qpos / qvel / qacc / ctrl and counts a warning.
  bool Finite() const {
    bool finite = d_->warning[mjWARN_BADQPOS].number + d_->warning[mjWARN_BADQVEL].number +
                      d_->warning[mjWARN_BADQACC].number + d_->warning[mjWARN_BADCTRL].number ==
                  0;
    for (int i = 0; i < m_->nq && finite; ++i) finite = std::isfinite(d_->qpos[i]);
    return finite;
  }

  void Diverged(int64_t k) {
    rep_.diverged = true;
    if (!rep_.fell) rep_.fell_at_s = (k + 1) * dt_;
    rep_.fell = true;
    ++rep_.steps;
    RGMT_LOG(WARNING) << "deploy: the simulation diverged at " << (k + 1) * dt_ << " s; stopping";
  }

  // Tracking against the reference of the next frame (where the step should have led), and
  // the paper's failure rule.
  void Track(int64_t k) {
    if (rep_.fell) return;
    const RefSample next = ref_->At(1);
    SetQpos(next.frame, scratch_->qpos);
    mj_kinematics(m_, scratch_.get());
    TrackedPositions(d_, tracked_, &robot_pos_);
    TrackedPositions(scratch_.get(), tracked_, &ref_pos_);
    tracker_.AddFrame(robot_pos_, ref_pos_);
    if (std::abs(d_->qpos[2] - next.frame.root_pos[2]) > cfg_.eval().failure_height_threshold_m()) {
      rep_.fell = true;
      rep_.fell_at_s = (k + 1) * dt_;
      RGMT_LOG(INFO) << "deploy: fell at " << rep_.fell_at_s << " s (root height " << d_->qpos[2]
                     << " m, reference " << next.frame.root_pos[2] << " m)";
    }
  }

  // Once per second of reference.
  void ShowProgress(int64_t k) {
    if (!o_.progress || (k + 1) * dt_ - last_progress_ < 1.0) return;
    last_progress_ = (k + 1) * dt_;
    o_.progress(F("%.1f", last_progress_) + " s | MPJPE " +
                F("%.1f", tracker_.frames() ? tracker_.Finish(false).mpjpe_mm : 0) +
                " mm | latency p50 " + F("%.2f", Percentile(latencies_, 0.5)) + " ms | " +
                (rep_.fell ? "FELL" : "tracking") +
                (ref_->stalled() ? " | stream stalled, fade " + F("%.2f", ref_->fade()) : ""));
  }

  RunnerReport Finish() {
    rep_.seconds = rep_.steps * dt_;
    const metrics::RolloutMetrics mm = tracker_.Finish(!rep_.fell);
    rep_.success = !rep_.fell && rep_.steps > 0;
    rep_.mpjpe_mm = mm.mpjpe_mm;
    rep_.dvel_mm = mm.dvel_mm;
    rep_.dacc_mm = mm.dacc_mm;
    rep_.latency_p50_ms = Percentile(latencies_, 0.5);
    rep_.latency_p99_ms = Percentile(latencies_, 0.99);
    rep_.latency_max_ms =
        latencies_.empty() ? 0 : *std::max_element(latencies_.begin(), latencies_.end());
    rep_.stream = ref_->counters();
    rep_.final_fade = ref_->fade();
    return rep_;
  }

  const RunnerOptions& o_;
  const config::RunConfig& cfg_;
  const config::ControlConfig& control_;
  const double dt_;
  sim::ModelPtr model_;
  mjModel* m_;
  sim::DataPtr robot_, scratch_;
  mjData* d_;
  const env::PdGains gains_;
  const std::array<int, sim::kNumTracked> tracked_;
  const env::ObsLayout layout_;
  nn::Policy policy_;
  ReferenceBuffer* ref_;
  const PollFn& poll_;
  env::ObservationHistory hist_;
  metrics::RolloutTracker tracker_;
  Clock::time_point t_start_, wall0_;
  std::vector<float> prop_;
  Eigen::MatrixXf obs_, mean_;
  std::array<double, sim::kNumJoints> q_tar_{}, lo_{}, hi_{};
  std::array<float, env::kActionDim> action_{};
  std::vector<double> robot_pos_, ref_pos_, latencies_;
  RunnerReport rep_;
  int overrun_streak_ = 0;
  double last_progress_ = 0;
};

}  // namespace

StatusOr<RunnerReport> RunPolicy(const RunnerOptions& o, const nn::Policy& policy,
                                 ReferenceBuffer* ref, const PollFn& poll) {
  RGMT_RETURN_IF_ERROR(CheckPolicyFits(policy, o.config, "policy"));
  RGMT_ASSIGN_OR_RETURN(sim::ModelPtr model, sim::LoadG1Model());
  return Runner(o, policy, ref, poll, std::move(model)).Run();
}

}  // namespace rgmt::deploy
