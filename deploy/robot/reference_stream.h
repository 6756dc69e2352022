// The deploy runner's reference (Sec. "Real-World Evaluation and Deployment"): a buffer of
// timestamped G1 reference frames, from a motion file or a live mocap stream, from which
// the 21-token window of the actor observation is built at the policy rate.
//
// Playback: the runner plays reference time t_play, one policy step (dt) per step. For a
// live stream t_play stays `lookahead` behind the newest frame (so the window's future
// tokens exist: 10 frames = 0.2 s by default); it starts once that much has arrived and is
// nudged back toward it when the source's clock and the runner's drift apart. Frames are
// resampled by timestamp (linear, slerp for the root), so a stream at another rate works.
//
// Imperfect streams, each counted, never an error: a duplicated frame (same frame number)
// is dropped; an out-of-order one still ahead of playback is inserted in order; a late one
// (behind playback) is dropped; a malformed one (non-finite, zero quaternion, wrong sizes)
// is refused; a new sender, or a frame number / timestamp that jumps back, is a restart
// (buffer cleared, playback re-synced). A stalled stream (nothing new for stall_hold_s)
// holds its last frame, then fades over stall_fade_s to the default standing pose (at the
// last root position and heading); new frames end the stall.
#ifndef RGMT_DEPLOY_ROBOT_REFERENCE_STREAM_H_
#define RGMT_DEPLOY_ROBOT_REFERENCE_STREAM_H_

#include <array>
#include <cstdint>
#include <deque>
#include <string>

#include "common/sim/model.h"
#include "common/util/status.h"

namespace rgmt::deploy {

// One reference frame in the simulator's terms.
struct RefFrame {
  double t = 0;                                 // timestamp (s)
  std::array<double, 3> root_pos{};             // world, m
  std::array<double, 4> root_quat{1, 0, 0, 0};  // w x y z, unit
  std::array<double, sim::kNumJoints> joints{};
};

struct StreamCounters {
  int64_t received = 0;  // frames accepted into the buffer
  int64_t duplicates = 0;
  int64_t out_of_order = 0;  // accepted, inserted before newer frames
  int64_t late = 0;          // dropped: behind playback
  int64_t malformed = 0;
  int64_t restarts = 0;
  int64_t gaps = 0;     // missing frame numbers (dropped at the source or on the way)
  int64_t stalls = 0;   // times the stream went silent for stall_hold_s
  int64_t resyncs = 0;  // playback re-synced to the lookahead
  bool operator==(const StreamCounters&) const = default;
};

struct ReferenceOptions {
  double dt = 0.02;           // policy step (s)
  int half_window = 10;       // L: tokens t-L .. t+L
  int lookahead_frames = 10;  // live: playback delay behind the newest frame
  double stall_hold_s = 0.2;  // live: hold the last frame this long
  double stall_fade_s = 1.0;  // live: then fade to standing over this long
  double keep_s = 10;         // live: frames older than playback - keep_s are forgotten
};

// The reference state of one token time.
struct RefSample {
  RefFrame frame;                   // pose at the time
  std::array<double, 3> lin_vel{};  // root, world (m/s)
  std::array<double, 3> ang_vel{};  // root, world (rad/s)
};

class ReferenceBuffer {
 public:
  // `live`: a stream (lookahead, stalls); otherwise a fixed motion (playback from its first
  // frame to its last).
  ReferenceBuffer(const ReferenceOptions& options, bool live);

  // Adds a frame that arrived at `now` (runner clock, s); `sender` names the stream
  // incarnation, `number` its frame number. Returns what happened to it (counted).
  enum class Added { kAccepted, kOutOfOrder, kDuplicate, kLate, kMalformed, kRestarted };
  Added Add(const RefFrame& frame, uint64_t number, const std::string& sender, double now);

  // True when playback can run: a fixed motion has >= 2 frames; a live stream has
  // `lookahead` of frames (or a stall / fade holds them).
  bool ready() const;
  // Advances playback by one step at runner time `now` (the first call starts it); nothing
  // while the buffer holds no frame.
  void Step(double now);
  // True once a fixed motion's playback passed its last frame.
  bool finished() const;

  // The reference at playback time + k steps, k in [-L, L]: resampled, clamped to the
  // buffered range, blended toward standing during a stall fade.
  RefSample At(int k) const;
  // 0 = following the stream; in (0, 1] = fading to standing; -1 = holding the last frame.
  double fade() const { return fade_; }
  bool stalled() const { return stalled_; }
  double playback_time() const { return t_play_; }
  const StreamCounters& counters() const { return counters_; }
  size_t size() const { return frames_.size(); }

 private:
  RefFrame Interpolate(double t) const;
  RefFrame Standing() const;

  ReferenceOptions options_;
  bool live_;
  std::deque<RefFrame> frames_;  // by timestamp
  std::deque<uint64_t> numbers_;
  std::string sender_;
  uint64_t last_number_ = 0;
  bool started_ = false;
  double t_play_ = 0;
  double last_arrival_ = 0;
  bool stalled_ = false;
  double fade_ = 0;
  StreamCounters counters_;
};

// Validates and normalizes a frame: finite values, non-zero quaternion (normalized).
Status CheckRefFrame(RefFrame* frame);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ROBOT_REFERENCE_STREAM_H_
