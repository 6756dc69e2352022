#include "deploy/robot/stream_source.h"

#include <chrono>
#include <cmath>
#include <map>
#include <random>
#include <thread>

#include "common/bus/typed.h"
#include "common/protocol/protocol.h"
#include "common/sim/model.h"
#include "common/util/log.h"
#include "proto/messages.pb.h"

namespace rgmt::deploy {
namespace {

using Clock = std::chrono::steady_clock;

// Root pose and joints of the CSV at time t (lerp, slerp; wxyz out).
void SampleCsv(const motion::CsvMotion& csv, double fps, double t, double* pos, double* quat_wxyz,
               double* joints) {
  const double x = std::clamp(t * fps, 0.0, static_cast<double>(csv.num_frames - 1));
  const int i = std::min(static_cast<int>(x), csv.num_frames - 1);
  const int j = std::min(i + 1, csv.num_frames - 1);
  const double u = x - i;
  const double* a = csv.frame(i);
  const double* b = csv.frame(j);
  for (int c = 0; c < 3; ++c) pos[c] = a[c] + (b[c] - a[c]) * u;
  // CSV quaternions are x y z w.
  double qa[4] = {a[6], a[3], a[4], a[5]}, qb[4] = {b[6], b[3], b[4], b[5]};
  double dot = 0;
  for (int c = 0; c < 4; ++c) dot += qa[c] * qb[c];
  if (dot < 0) {
    for (double& v : qb) v = -v;
  }
  double n = 0;
  for (int c = 0; c < 4; ++c) {
    quat_wxyz[c] = qa[c] + (qb[c] - qa[c]) * u;  // nlerp: frames are close
    n += quat_wxyz[c] * quat_wxyz[c];
  }
  n = std::sqrt(n);
  for (int c = 0; c < 4; ++c) quat_wxyz[c] /= n;
  for (int k = 0; k < sim::kNumJoints; ++k) {
    joints[k] = a[motion::kCsvJointColumn + k] +
                (b[motion::kCsvJointColumn + k] - a[motion::kCsvJointColumn + k]) * u;
  }
}

}  // namespace

Status ValidateStreamOptions(const StreamOptions& o) {
  if (!(o.source_fps > 0))
    return InvalidArgumentError("--fps (" + std::to_string(o.source_fps) + ") must be > 0");
  if (!(o.rate_hz >= 0))
    return InvalidArgumentError("--rate (" + std::to_string(o.rate_hz) + ") must be >= 0");
  if (!(o.jitter_ms >= 0))
    return InvalidArgumentError("--jitter-ms (" + std::to_string(o.jitter_ms) + ") must be >= 0");
  if (!(o.drop >= 0 && o.drop < 1))
    return InvalidArgumentError("--drop (" + std::to_string(o.drop) + ") must be in [0, 1)");
  if (!(o.root_drift_m_per_s >= 0)) return InvalidArgumentError("--root-drift must be >= 0");
  if (!(o.pose_noise_rad >= 0)) return InvalidArgumentError("--pose-noise must be >= 0");
  return OkStatus();
}

StatusOr<StreamStats> RunStream(const StreamOptions& o, const motion::CsvMotion& csv,
                                bus::Bus* bus) {
  RGMT_RETURN_IF_ERROR(ValidateStreamOptions(o));
  if (csv.num_frames < 1) return InvalidArgumentError("the motion has no frames");
  RGMT_ASSIGN_OR_RETURN(auto pub, protocol::MakePublisher(*bus, protocol::kMocap));
  protocol::HeaderStamper stamper(bus->run_id(), protocol::MakeSenderId("stream"));
  const double rate = o.rate_hz > 0 ? o.rate_hz : o.source_fps;
  const double duration = (csv.num_frames - 1) / o.source_fps;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> normal(0, 1);
  const double heading = 2 * M_PI * unit(rng);
  const auto deadline = Clock::now() + std::chrono::duration<double>(o.wait_for_reader_s);
  while (pub->NumMatched() == 0 && Clock::now() < deadline && !(o.stop && o.stop->load())) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  StreamStats st;
  std::multimap<double, wire::MocapFrame> pending;  // by send time (s from start)
  const auto t0 = Clock::now();
  auto flush_due = [&](double now_s, bool all) -> Status {
    while (!pending.empty() && (all || pending.begin()->first <= now_s)) {
      if (o.realtime) {
        std::this_thread::sleep_until(t0 +
                                      std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(pending.begin()->first)));
      }
      wire::MocapFrame& f = pending.begin()->second;
      stamper.Stamp(protocol::kMocap, f.mutable_header());
      const Status s = pub->Publish(f, bus::Duration(1.0));
      if (!s.ok() && s.code() != StatusCode::kDeadlineExceeded) return s;
      ++st.sent;
      pending.erase(pending.begin());
    }
    return OkStatus();
  };
  for (int64_t n = 0;; ++n) {
    if (o.stop != nullptr && o.stop->load()) break;
    if (o.stop_after_frames >= 0 && n >= o.stop_after_frames) {
      RGMT_LOG(INFO) << "stream: stopping after " << n << " frames (--stop-after)";
      std::_Exit(0);  // a source that dies: no goodbye, no flush
    }
    const double t = n / rate;
    if (!o.loop && t > duration + 1e-9) break;
    const double t_motion = o.loop ? std::fmod(t, duration + 1.0 / o.source_fps) : t;
    wire::MocapFrame f;
    f.set_frame(static_cast<uint64_t>(n));
    f.set_timestamp_s(t);
    double pos[3], quat[4], joints[sim::kNumJoints];
    SampleCsv(csv, o.source_fps, t_motion, pos, quat, joints);
    pos[0] += o.root_drift_m_per_s * t * std::cos(heading);
    pos[1] += o.root_drift_m_per_s * t * std::sin(heading);
    for (double& q : joints) q += o.pose_noise_rad * normal(rng);
    for (double v : pos) f.add_root_pos(v);
    for (double v : quat) f.add_root_quat(v);
    for (double v : joints) f.add_joint_pos(v);
    ++st.frames;
    if (unit(rng) < o.drop) {
      ++st.dropped;
    } else {
      const double send = t + (o.jitter_ms > 0 ? unit(rng) * o.jitter_ms * 1e-3 : 0.0);
      pending.emplace(send, std::move(f));
    }
    RGMT_RETURN_IF_ERROR(flush_due(t, false));
  }
  RGMT_RETURN_IF_ERROR(flush_due(0, true));
  (void)pub->raw().Flush(bus::Duration(2.0));
  return st;
}

}  // namespace rgmt::deploy
