#include "deploy/robot/reference_stream.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>

namespace rgmt::deploy {
namespace {

double Lerp(double a, double b, double u) { return a + (b - a) * u; }

void Slerp(const std::array<double, 4>& a, std::array<double, 4> b, double u,
           std::array<double, 4>* out) {
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (dot < 0) {
    for (double& v : b) v = -v;
    dot = -dot;
  }
  double wa = 1 - u, wb = u;
  if (dot < 0.9995) {
    const double th = std::acos(std::clamp(dot, -1.0, 1.0));
    wa = std::sin((1 - u) * th) / std::sin(th);
    wb = std::sin(u * th) / std::sin(th);
  }
  double n = 0;
  for (int k = 0; k < 4; ++k) {
    (*out)[k] = wa * a[k] + wb * b[k];
    n += (*out)[k] * (*out)[k];
  }
  n = std::sqrt(n);
  for (double& v : *out) v /= n;
}

// Heading-only quaternion (yaw of q, no roll / pitch).
std::array<double, 4> Heading(const std::array<double, 4>& q) {
  const double yaw =
      std::atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
  return {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
}

}  // namespace

Status CheckRefFrame(RefFrame* f) {
  auto finite = [](const auto& a) {
    return std::all_of(a.begin(), a.end(), [](double v) { return std::isfinite(v); });
  };
  if (!std::isfinite(f->t) || !finite(f->root_pos) || !finite(f->root_quat) || !finite(f->joints)) {
    return InvalidArgumentError("a value is not finite");
  }
  // Finite but no pose (two frames 1e308 apart have an infinite velocity; the
  // reference_stream fuzz target holds At() to finite samples): a timestamp beyond 1e12 s, a
  // root beyond 1e4 m, a joint beyond 100 rad.
  auto within = [](const auto& a, double bound) {
    return std::all_of(a.begin(), a.end(), [bound](double v) { return std::abs(v) <= bound; });
  };
  if (std::abs(f->t) > 1e12 || !within(f->root_pos, 1e4) || !within(f->joints, 100.0) ||
      !within(f->root_quat, 1e6)) {
    return InvalidArgumentError(
        "a value is beyond any pose (|t| <= 1e12 s, |root| <= 1e4 m, "
        "|joint| <= 100 rad)");
  }
  double n = 0;
  for (double v : f->root_quat) n += v * v;
  n = std::sqrt(n);
  if (n < 1e-6) return InvalidArgumentError("the root quaternion is zero");
  for (double& v : f->root_quat) v /= n;
  return OkStatus();
}

ReferenceBuffer::ReferenceBuffer(const ReferenceOptions& options, bool live)
    : options_(options), live_(live) {}

ReferenceBuffer::Added ReferenceBuffer::Add(const RefFrame& in, uint64_t number,
                                            const std::string& sender, double now) {
  RefFrame f = in;
  if (!CheckRefFrame(&f).ok()) {
    ++counters_.malformed;
    return Added::kMalformed;
  }
  Added result = Added::kAccepted;
  // A new sender, or a frame number / time far behind the newest: the stream restarted.
  const bool restart = !frames_.empty() && (sender != sender_ || number + 50 < last_number_ ||
                                            f.t + 1.0 < frames_.back().t);
  if (restart) {
    ++counters_.restarts;
    frames_.clear();
    numbers_.clear();
    started_ = false;
    result = Added::kRestarted;
  }
  sender_ = sender;
  if (std::find(numbers_.begin(), numbers_.end(), number) != numbers_.end()) {
    ++counters_.duplicates;
    return Added::kDuplicate;
  }
  if (live_ && started_ && !stalled_ && f.t < t_play_ - options_.half_window * options_.dt) {
    ++counters_.late;
    return Added::kLate;
  }
  if (!frames_.empty() && number > last_number_ && number - last_number_ > 1 &&
      result != Added::kRestarted) {
    // Saturating: a sender's numbers may jump anywhere in 64 bits.
    const uint64_t missing = number - last_number_ - 1;
    const auto room = static_cast<uint64_t>(INT64_MAX - counters_.gaps);
    counters_.gaps += static_cast<int64_t>(std::min(missing, room));
  }
  if (frames_.empty() || f.t > frames_.back().t) {
    frames_.push_back(f);
    numbers_.push_back(number);
  } else {
    // Out of order but still useful: into its place by time.
    size_t i = frames_.size();
    while (i > 0 && frames_[i - 1].t > f.t) --i;
    if (i > 0 && frames_[i - 1].t == f.t) {
      ++counters_.duplicates;
      return Added::kDuplicate;
    }
    frames_.insert(frames_.begin() + static_cast<std::ptrdiff_t>(i), f);
    numbers_.insert(numbers_.begin() + static_cast<std::ptrdiff_t>(i), number);
    if (number < last_number_) {
      counters_.gaps = std::max<int64_t>(0, counters_.gaps - 1);  // it was counted missing
    }
    ++counters_.out_of_order;
    if (result == Added::kAccepted) result = Added::kOutOfOrder;
  }
  last_number_ = std::max(last_number_, number);
  ++counters_.received;
  last_arrival_ = now;
  if (stalled_) {
    // The stream is back: follow it again from the lookahead.
    stalled_ = false;
    fade_ = 0;
    t_play_ = frames_.back().t - options_.lookahead_frames * options_.dt;
    ++counters_.resyncs;
  }
  // Forget what playback left behind.
  while (live_ && frames_.size() > 2 && frames_[1].t < t_play_ - options_.keep_s) {
    frames_.pop_front();
    numbers_.pop_front();
  }
  return result;
}

bool ReferenceBuffer::ready() const {
  if (frames_.size() < 2) return started_ && !frames_.empty();
  if (!live_) return true;
  return started_ ||
         frames_.back().t - frames_.front().t >= options_.lookahead_frames * options_.dt;
}

bool ReferenceBuffer::finished() const {
  return !live_ && started_ && !frames_.empty() && t_play_ > frames_.back().t + 1e-9;
}

void ReferenceBuffer::Step(double now) {
  if (frames_.empty()) return;  // nothing to play yet (found by the reference_stream fuzz target)
  const double lookahead = options_.lookahead_frames * options_.dt;
  if (!started_) {
    started_ = true;
    t_play_ = live_ ? frames_.back().t - lookahead : frames_.front().t;
    last_arrival_ = std::max(last_arrival_, now);
    return;
  }
  t_play_ += options_.dt;
  if (!live_) return;
  const double silence = now - last_arrival_;
  if (silence > options_.stall_hold_s) {
    if (!stalled_) ++counters_.stalls;
    stalled_ = true;
    fade_ = std::min(1.0, (silence - options_.stall_hold_s) / options_.stall_fade_s);
    if (fade_ <= 0) fade_ = -1;
    return;
  }
  // Clock drift between the source and the runner: steer playback back to the lookahead.
  const double lag = frames_.back().t - t_play_;
  if (std::abs(lag - lookahead) > 2 * lookahead) {
    t_play_ = frames_.back().t - lookahead;
    ++counters_.resyncs;
  } else {
    t_play_ += 0.05 * (lag - lookahead);
  }
}

RefFrame ReferenceBuffer::Interpolate(double t) const {
  if (t <= frames_.front().t) return frames_.front();
  if (t >= frames_.back().t) return frames_.back();
  const auto hi = std::lower_bound(frames_.begin(), frames_.end(), t,
                                   [](const RefFrame& f, double x) { return f.t < x; });
  const RefFrame& b = *hi;
  const RefFrame& a = *(hi - 1);
  const double u = (t - a.t) / (b.t - a.t);
  RefFrame out;
  out.t = t;
  for (int k = 0; k < 3; ++k) out.root_pos[k] = Lerp(a.root_pos[k], b.root_pos[k], u);
  Slerp(a.root_quat, b.root_quat, u, &out.root_quat);
  for (int j = 0; j < sim::kNumJoints; ++j) out.joints[j] = Lerp(a.joints[j], b.joints[j], u);
  return out;
}

RefFrame ReferenceBuffer::Standing() const {
  const RefFrame& last = frames_.back();
  RefFrame s;
  s.t = last.t;
  s.root_pos = {last.root_pos[0], last.root_pos[1], sim::kDefaultBaseHeight};
  s.root_quat = Heading(last.root_quat);
  for (int j = 0; j < sim::kNumJoints; ++j) s.joints[j] = sim::kDefaultPose[j];
  return s;
}

RefSample ReferenceBuffer::At(int k) const {
  RefSample out;
  if (frames_.empty()) return out;
  const double t = t_play_ + k * options_.dt;
  RefFrame a = Interpolate(t), b = Interpolate(t + options_.dt);
  if (stalled_ && fade_ > 0) {
    const RefFrame stand = Standing();
    for (RefFrame* f : {&a, &b}) {
      const RefFrame held = frames_.back();
      for (int c = 0; c < 3; ++c) f->root_pos[c] = Lerp(held.root_pos[c], stand.root_pos[c], fade_);
      Slerp(held.root_quat, stand.root_quat, fade_, &f->root_quat);
      for (int j = 0; j < sim::kNumJoints; ++j)
        f->joints[j] = Lerp(held.joints[j], stand.joints[j], fade_);
    }
  }
  out.frame = a;
  if (stalled_) return out;  // held or fading: no motion
  for (int c = 0; c < 3; ++c) out.lin_vel[c] = (b.root_pos[c] - a.root_pos[c]) / options_.dt;
  // World angular velocity from q_b = dq q_a: dq = q_b q_a^-1.
  double qa[4] = {a.root_quat[0], a.root_quat[1], a.root_quat[2], a.root_quat[3]}, inv[4], dq[4];
  double qb[4] = {b.root_quat[0], b.root_quat[1], b.root_quat[2], b.root_quat[3]};
  mju_negQuat(inv, qa);
  mju_mulQuat(dq, qb, inv);
  double w[3];
  mju_quat2Vel(w, dq, options_.dt);
  for (int c = 0; c < 3; ++c) out.ang_vel[c] = w[c];
  return out;
}

}  // namespace rgmt::deploy
