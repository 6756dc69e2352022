// `rgmt render` (deploy/analysis/render.h).
#include <iostream>

#include "common/config/config.h"
#include "common/motion/csv_reader.h"
#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/nn/network_io.h"
#include "common/util/flags.h"
#include "deploy/analysis/render.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {

int RenderMain(const std::vector<std::string>& args) {
  std::string checkpoint, motion_path, config_path, out;
  std::vector<std::string> sets;
  int64_t clip = 0, width = 640, height = 480, seed = 1;
  double fps = 30, max_seconds = 0;
  bool replay = false, randomize = false, fast = false;
  int64_t stride = 1;
  FlagParser flags(
      "rgmt render (--checkpoint CKPT | --replay) --motion LIB|CSV [--clip N] -o OUT.mp4",
      "Renders a policy's rollout from the clip's first frame with MuJoCo's own renderer\n"
      "(offscreen, software GL: no display or GPU needed) and encodes it with ffmpeg: the\n"
      "robot solid, the reference as a translucent green ghost over it, a camera tracking\n"
      "the pelvis, the clip name, time and the frame's MPJPE as text; one frame per policy\n"
      "step. --replay renders the reference alone. The output's extension picks the format:\n"
      ".mp4 (H.264), .webm (VP9), .mkv, .gif. Written atomically.");
  flags.AddString("checkpoint", &checkpoint, "policy checkpoint (.rgmtw); not with --replay");
  flags.AddString("motion", &motion_path, "motion library (.motionlib) or a G1 CSV", true);
  flags.AddInt("clip", &clip,
               "which clip of the library, in `rgmt motion inspect` order (default 0)");
  flags.AddDouble("fps", &fps, "frame rate of a CSV --motion (default 30)");
  flags.AddString("o", &out, "output video (.mp4, .webm, .mkv, .gif)", true);
  flags.AddString("config", &config_path,
                  "run config (env: control, terminations); default RUN/config.textproto beside "
                  "RUN/checkpoints/CKPT, else the embedded one");
  flags.AddRepeated("set", &sets, "override one config field");
  flags.AddBool("replay", &replay, "render the reference alone");
  flags.AddBool("randomize", &randomize, "domain randomisation during the rollout");
  flags.AddInt("seed", &seed, "rollout seed (default 1)");
  flags.AddInt("width", &width, "frame width in pixels (default 640)");
  flags.AddInt("height", &height, "frame height in pixels (default 480)");
  flags.AddInt("stride", &stride, "one video frame every N policy steps (default 1: 50 fps)");
  flags.AddBool("fast", &fast,
                "no shadows or floor reflections (about twice as fast in software GL)");
  flags.AddDouble("max-seconds", &max_seconds,
                  "stop after this much clip time (default: the clip's end or a fall)");
  if (auto rc = ParseOrExit(flags, args, "render")) return *rc;
  if (replay == !checkpoint.empty()) {
    std::cerr << "rgmt render: give exactly one of --checkpoint CKPT and --replay\n";
    return kExitBadInput;
  }
  if (config_path.empty() && !checkpoint.empty())
    config_path = RunConfigBesideCheckpoint(checkpoint);
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt render: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<motion::MotionLibrary> lib = motion::ReadLibraryOrCsv(
      motion_path, motion::ImportOptions::FromConfig(cfg->motions(), fps, "render"));
  if (!lib.ok()) {
    std::cerr << "rgmt render: " << lib.status().message() << "\n";
    return ExitCodeFor(lib.status());
  }
  auto library = std::make_shared<const motion::MotionLibrary>(std::move(lib).value());
  const std::vector<motion::ClipRef> clips = motion::AllClips(*library);
  if (clip < 0 || clip >= static_cast<int64_t>(clips.size())) {
    std::cerr << "rgmt render: --clip (" << clip << ") must be in [0, " << clips.size() << ") for "
              << motion_path << " (`rgmt motion inspect` lists them)\n";
    return kExitBadInput;
  }
  std::unique_ptr<nn::Policy> policy;
  if (!replay) {
    StatusOr<std::unique_ptr<nn::Policy>> p = nn::LoadPolicy(checkpoint);
    if (!p.ok()) {
      std::cerr << "rgmt render: " << p.status().message() << "\n";
      return ExitCodeFor(p.status());
    }
    policy = std::move(p).value();
  }
  RenderOptions o;
  o.width = static_cast<int>(width);
  o.height = static_cast<int>(height);
  o.replay = replay;
  o.randomize = randomize;
  o.seed = static_cast<uint64_t>(seed);
  o.max_seconds = max_seconds;
  o.frame_stride = static_cast<int>(stride);
  o.shadows = !fast;
  StatusOr<RenderReport> r = RenderClip(*cfg, policy.get(), library, clips[clip], o, out);
  if (!r.ok()) {
    std::cerr << "rgmt render: " << r.status().message() << "\n";
    return ExitCodeFor(r.status());
  }
  std::cout << "wrote " << out << ": " << r->clip_name << ", " << r->frames << " frames at "
            << r->fps << " fps (" << r->frames / r->fps << " s), "
            << (replay ? "reference replay" : (r->fell ? "fell" : "stood to the end"))
            << (replay ? std::string()
                       : ", MPJPE " + std::to_string(static_cast<int>(std::lround(r->mpjpe_mm))) +
                             " mm")
            << "\n";
  return kExitOk;
}

}  // namespace rgmt::deploy
