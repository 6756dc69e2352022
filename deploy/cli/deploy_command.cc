// `rgmt deploy` (deploy/robot/policy_runner.h) and `rgmt stream` (deploy/robot/stream_source.h).
#include <filesystem>
#include <iostream>
#include <sstream>

#include "common/bus/make_bus.h"
#include "common/config/config.h"
#include "common/motion/csv_reader.h"
#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/motion/motion_view.h"
#include "common/nn/gemm.h"
#include "common/nn/network_io.h"
#include "common/protocol/process.h"
#include "common/protocol/protocol.h"
#include "common/util/flags.h"
#include "common/util/log.h"
#include "deploy/cli/commands.h"
#include "deploy/robot/policy_runner.h"
#include "deploy/robot/stream_source.h"

namespace rgmt::deploy {
namespace {

// A fixed reference: one motion of a library (all its frames, or one clip), or a CSV file.
StatusOr<motion::Motion> LoadMotion(const std::string& path, double csv_fps, int64_t index,
                                    const config::RunConfig& cfg) {
  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib,
                        motion::ReadLibraryOrCsv(path, motion::ImportOptions::FromConfig(
                                                           cfg.motions(), csv_fps, "deploy")));
  if (path.ends_with(".csv")) index = 0;  // the CSV's one motion
  if (index < 0 || index >= lib.motions_size()) {
    return InvalidArgumentError(path + ": --motion-index (" + std::to_string(index) +
                                ") must be in [0, " + std::to_string(lib.motions_size()) + ")");
  }
  return lib.motions(static_cast<int>(index));
}

// The reference buffer's options from the run config.
ReferenceOptions ReferenceOptionsFrom(const config::RunConfig& cfg) {
  const config::ControlConfig& control = cfg.env().control();
  ReferenceOptions ro;
  ro.dt = control.physics_dt_s() * control.decimation();
  ro.half_window = cfg.env().observation().ref_half_window();
  ro.lookahead_frames = cfg.deploy().lookahead_frames();
  ro.stall_hold_s = cfg.deploy().stall_hold_s();
  ro.stall_fade_s = cfg.deploy().stall_fade_s();
  return ro;
}

// The live reference: the deploy role's bus and a checked Inbox on the mocap topic; poll
// moves what arrived into the buffer.
struct MocapStream {
  std::unique_ptr<bus::Bus> bus;
  std::unique_ptr<protocol::Inbox<wire::MocapFrame>> inbox;
  PollFn poll;
};

StatusOr<std::unique_ptr<MocapStream>> OpenMocapStream(const config::RunConfig& cfg) {
  auto s = std::make_unique<MocapStream>();
  StatusOr<std::unique_ptr<bus::Bus>> b = bus::MakeBus(cfg.runtime(), cfg.run_id(), "deploy");
  if (!b.ok()) return Status(b.status().code(), "bus: " + b.status().message());
  s->bus = std::move(*b);
  auto in = protocol::Inbox<wire::MocapFrame>::Create(*s->bus, protocol::kMocap, 1024,
                                                      protocol::CheckMocapFrame);
  if (!in.ok()) return InternalError(in.status().message());
  s->inbox = std::move(*in);
  protocol::Inbox<wire::MocapFrame>* inbox = s->inbox.get();
  s->poll = [inbox](ReferenceBuffer* buffer, double now) {
    wire::MocapFrame f;
    while (inbox->Take(bus::Duration(0), &f)) {
      RefFrame r;
      r.t = f.timestamp_s();
      for (int c = 0; c < 3; ++c) r.root_pos[c] = f.root_pos(c);
      for (int c = 0; c < 4; ++c) r.root_quat[c] = f.root_quat(c);
      for (int j = 0; j < sim::kNumJoints; ++j) r.joints[j] = f.joint_pos(j);
      buffer->Add(r, f.frame(), f.header().sender(), now);
    }
  };
  RGMT_LOG(INFO) << "deploy: waiting for the mocap stream on "
                 << bus::FullTopicName(cfg.run_id(), protocol::kMocap.name());
  return s;
}

// The fixed reference: every frame of motion `index` of `path` into `ref`; the motion must
// be at the policy's rate (1 / ref's dt).
Status FillFromMotion(const std::string& path, double fps, int64_t index,
                      const config::RunConfig& cfg, double dt, ReferenceBuffer* ref) {
  RGMT_ASSIGN_OR_RETURN(motion::Motion m, LoadMotion(path, fps, index, cfg));
  const motion::MotionView view(m);
  if (std::abs(view.fps() * dt - 1.0) > 1e-6) {
    std::ostringstream msg;  // the rates as ostream prints them ("30 Hz", "50 Hz")
    msg << path << " is at " << view.fps() << " Hz; the policy runs at " << 1.0 / dt
        << " Hz (import it at that rate)";
    return InvalidArgumentError(msg.str());
  }
  double qpos[sim::kNq];
  for (int i = 0; i < view.num_frames(); ++i) {
    view.Qpos(i, qpos);
    RefFrame r;
    r.t = i * dt;
    for (int c = 0; c < 3; ++c) r.root_pos[c] = qpos[c];
    for (int c = 0; c < 4; ++c) r.root_quat[c] = qpos[3 + c];
    for (int j = 0; j < sim::kNumJoints; ++j) r.joints[j] = qpos[7 + j];
    ref->Add(r, static_cast<uint64_t>(i), "file", 0);
  }
  return OkStatus();
}

}  // namespace

int DeployMain(const std::vector<std::string>& args) {
  std::string checkpoint, motion_path, config_path, format = "table";
  std::vector<std::string> sets;
  bool stream = false, no_realtime = false;
  double duration = 0, fps = 30, start_timeout = 30;
  int64_t motion_index = 0;
  double added_latency_ms = 0;
  FlagParser flags(
      "rgmt deploy --checkpoint CKPT (--motion FILE | --stream) [--config C] [--set path=value]...",
      "Runs a trained policy at 50 Hz (PD at 500 Hz in MuJoCo, standing in for the robot)\n"
      "against a fixed reference (--motion: a .motionlib, or a G1 CSV at --fps) or a live\n"
      "mocap stream (--stream: topic rgmt/<run_id>/mocap, e.g. from `rgmt stream`). Prints\n"
      "the latency of observation building + inference (p50/p99/max), tracking error\n"
      "(MPJPE, d_vel, d_acc), whether the robot fell, and the stream's imperfections.\n"
      "Exit 0 when it ran (fallen or not), 2 on bad input, 1 on a runtime failure.");
  flags.AddString("checkpoint", &checkpoint, "policy checkpoint (.rgmtw)", true);
  flags.AddString("motion", &motion_path, "fixed reference: a motion library or a CSV");
  flags.AddInt("motion-index", &motion_index, "which motion of the library (default 0)");
  flags.AddDouble("fps", &fps, "frame rate of a CSV --motion (default 30)");
  flags.AddBool("stream", &stream, "follow a live mocap stream instead");
  flags.AddDouble("duration", &duration,
                  "stop after S seconds (default: the motion's end; --stream: until Ctrl-C)");
  flags.AddDouble("start-timeout", &start_timeout,
                  "--stream: give up if no stream within S seconds (default 30)");
  flags.AddBool("no-realtime", &no_realtime, "run as fast as possible instead of at 50 Hz");
  flags.AddString("config", &config_path,
                  "run config the policy was trained with (observation, control, deploy)");
  flags.AddRepeated("set", &sets,
                    "override one config field, e.g. --set deploy.lookahead_frames=5");
  flags.AddString("format", &format, "table or json");
  flags.AddDouble("added-latency-ms", &added_latency_ms,
                  "testing: busy time added to each inference (trips the watchdog)");
  if (auto rc = ParseOrExit(flags, args, "deploy")) return *rc;
  if (stream == !motion_path.empty()) {
    std::cerr << "rgmt deploy: give exactly one of --motion FILE and --stream\n";
    return kExitBadInput;
  }
  if (format != "table" && format != "json") {
    std::cerr << "rgmt deploy: --format (" << format << ") must be table or json\n";
    return kExitBadInput;
  }
  std::vector<std::string> all = protocol::EnvironmentOverrides();
  all.insert(all.end(), sets.begin(), sets.end());
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, all);
  if (!cfg.ok()) {
    std::cerr << "rgmt deploy: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<std::unique_ptr<nn::Policy>> policy = nn::LoadPolicy(checkpoint);
  if (!policy.ok()) {
    std::cerr << "rgmt deploy: " << policy.status().message() << "\n";
    return kExitBadInput;
  }
  if (Status fits = CheckPolicyFits(**policy, *cfg, checkpoint); !fits.ok()) {
    std::cerr << "rgmt deploy: " << fits.message() << "\n";
    return kExitBadInput;
  }
  const ReferenceOptions ro = ReferenceOptionsFrom(*cfg);
  ReferenceBuffer ref(ro, stream);
  RunnerOptions o;
  o.config = *cfg;
  o.realtime = !no_realtime;
  o.duration_s = duration;
  o.start_timeout_s = start_timeout;
  o.added_latency_s = added_latency_ms * 1e-3;
  o.stop = InstallStopSignals();
  o.progress = [](const std::string& line) { RGMT_LOG(INFO) << "deploy: " << line; };

  std::unique_ptr<MocapStream> live;
  PollFn poll = [](ReferenceBuffer*, double) {};
  if (stream) {
    StatusOr<std::unique_ptr<MocapStream>> opened = OpenMocapStream(*cfg);
    if (!opened.ok()) {
      std::cerr << "rgmt deploy: " << opened.status().message() << "\n";
      return ExitCodeFor(opened.status());
    }
    live = std::move(*opened);
    poll = live->poll;
  } else if (Status s = FillFromMotion(motion_path, fps, motion_index, *cfg, ro.dt, &ref);
             !s.ok()) {
    std::cerr << "rgmt deploy: " << s.message() << "\n";
    return ExitCodeFor(s);
  }
  // The robot's control loop allocates nothing (the Eigen products; oneDNN may allocate).
  nn::SetGemmBackend(nn::GemmBackend::kEigen);
  StatusOr<RunnerReport> rep = RunPolicy(o, **policy, &ref, poll);
  if (!rep.ok()) {
    std::cerr << "rgmt deploy: " << rep.status().message() << "\n";
    return ExitCodeFor(rep.status());
  }
  if (live) rep->stream.malformed += static_cast<int64_t>(live->inbox->refusals().total());
  std::cout << (format == "json" ? rep->Json() + "\n" : rep->Table());
  return kExitOk;
}

int StreamMain(const std::vector<std::string>& args) {
  std::string motion_path, config_path;
  std::vector<std::string> sets;
  StreamOptions o;
  int64_t seed = 1, stop_after = -1;
  bool loop = false, no_realtime = false;
  FlagParser flags(
      "rgmt stream --motion CSV [--fps F] [--rate HZ] [--jitter-ms J] [--drop P] [--root-drift "
      "M_PER_S] "
      "[--pose-noise RAD]",
      "Publishes a G1 motion CSV as a live mocap stream on rgmt/<run_id>/mocap (Fast DDS, the\n"
      "run config's transport and domain), in real time, with the imperfections of inertial\n"
      "capture: timing jitter, dropped frames, root drift, pose noise. `rgmt deploy --stream`\n"
      "follows it.");
  flags.AddString("motion", &motion_path, "G1 motion CSV (root xyz, quat xyzw, 29 joints per row)",
                  true);
  flags.AddDouble("fps", &o.source_fps, "frame rate of the CSV (default 30)");
  flags.AddDouble("rate", &o.rate_hz, "published frame rate (default: the CSV's)");
  flags.AddDouble("jitter-ms", &o.jitter_ms, "each frame leaves up to J ms late (default 0)");
  flags.AddDouble("drop", &o.drop, "probability of dropping a frame (default 0)");
  flags.AddDouble("root-drift", &o.root_drift_m_per_s, "horizontal root drift, m/s (default 0)");
  flags.AddDouble("pose-noise", &o.pose_noise_rad, "joint-angle noise std, rad (default 0)");
  flags.AddInt("seed", &seed, "noise seed (default 1)");
  flags.AddBool("loop", &loop, "start over at the end, forever");
  flags.AddBool("no-realtime", &no_realtime, "send as fast as possible");
  flags.AddInt("stop-after", &stop_after, "testing: die (no goodbye) after N frames");
  flags.AddString("config", &config_path, "run config (run_id, runtime transport / domain)");
  flags.AddRepeated("set", &sets, "override one config field");
  if (auto rc = ParseOrExit(flags, args, "stream")) return *rc;
  o.seed = static_cast<uint64_t>(seed);
  o.loop = loop;
  o.realtime = !no_realtime;
  o.stop_after_frames = stop_after;
  if (Status v = ValidateStreamOptions(o); !v.ok()) {
    std::cerr << "rgmt stream: " << v.message() << "\n";
    return kExitBadInput;
  }
  std::vector<std::string> all = protocol::EnvironmentOverrides();
  all.insert(all.end(), sets.begin(), sets.end());
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, all);
  if (!cfg.ok()) {
    std::cerr << "rgmt stream: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<motion::CsvMotion> csv = motion::ReadMotionCsv(motion_path);
  if (!csv.ok()) {
    std::cerr << "rgmt stream: " << csv.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<std::unique_ptr<bus::Bus>> b = bus::MakeBus(cfg->runtime(), cfg->run_id(), "deploy");
  if (!b.ok()) {
    std::cerr << "rgmt stream: bus: " << b.status().message() << "\n";
    return ExitCodeFor(b.status());
  }
  o.stop = InstallStopSignals();
  StatusOr<StreamStats> st = RunStream(o, *csv, b->get());
  if (!st.ok()) {
    std::cerr << "rgmt stream: " << st.status().message() << "\n";
    return ExitCodeFor(st.status());
  }
  std::cout << "stream: " << st->frames << " frames, " << st->sent << " sent, " << st->dropped
            << " dropped\n";
  return kExitOk;
}

}  // namespace rgmt::deploy
