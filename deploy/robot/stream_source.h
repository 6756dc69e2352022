// `rgmt stream`: publishes a motion file as a live mocap stream (proto MocapFrame on topic
// protocol::kMocap), with the imperfections of inertial capture the paper names, so teleoperation
// robustness can be measured: timing jitter (each frame leaves up to J ms late, so frames
// can overtake each other), root drift (a horizontal offset growing at M m/s in a random
// heading), pose noise (Gaussian on every joint angle), dropped frames (probability P; the
// frame number still counts up). Timestamps are the capture times; frames are resampled
// from the file's rate to `rate_hz`.
#ifndef RGMT_DEPLOY_ROBOT_STREAM_SOURCE_H_
#define RGMT_DEPLOY_ROBOT_STREAM_SOURCE_H_

#include <atomic>
#include <cstdint>
#include <string>

#include "common/bus/bus.h"
#include "common/motion/csv_reader.h"
#include "common/util/status.h"

namespace rgmt::deploy {

struct StreamOptions {
  double source_fps = 30;         // the CSV's frame rate
  double rate_hz = 0;             // published rate; 0 = source_fps
  double jitter_ms = 0;           // uniform extra send delay in [0, J] ms
  double drop = 0;                // probability a frame is not sent
  double root_drift_m_per_s = 0;  // horizontal root drift
  double pose_noise_rad = 0;      // joint-angle noise (std)
  uint64_t seed = 1;
  bool loop = false;  // start over at the end (same stream: timestamps go on)
  bool realtime = true;
  double wait_for_reader_s = 10;  // wait this long for a subscriber before sending
  const std::atomic<bool>* stop = nullptr;
  // Kills the source after this many frames without a goodbye (tests: a dead stream).
  int64_t stop_after_frames = -1;
};

struct StreamStats {
  int64_t frames = 0;  // frames generated
  int64_t sent = 0;
  int64_t dropped = 0;
};

// Checks StreamOptions; kInvalidArgument naming the flag.
Status ValidateStreamOptions(const StreamOptions& options);

// Publishes `csv` until it ends (or forever with loop) or *stop. Errors: the bus.
StatusOr<StreamStats> RunStream(const StreamOptions& options, const motion::CsvMotion& csv,
                                bus::Bus* bus);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ROBOT_STREAM_SOURCE_H_
