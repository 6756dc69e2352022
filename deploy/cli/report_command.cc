// `rgmt report RUN... -o report.html` (deploy/analysis/report.h).
#include <filesystem>
#include <iostream>

#include "common/config/config.h"
#include "common/util/flags.h"
#include "deploy/analysis/report.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {

int ReportMain(const std::vector<std::string>& args) {
  std::vector<std::string> runs, checkpoints, sets;
  std::string out, config_path, sets_run, heatmap;
  int64_t seeds = 0, threads = 0;
  bool no_videos = false;
  double video_seconds = 4;
  FlagParser flags(
      "rgmt report RUN... -o report.html [--checkpoint LABEL=CKPT]... [--seeds N]",
      "Writes one self-contained HTML page (inline SVG, no network): learning curves of each\n"
      "run, generalist vs specialist success during training, the paper's results table for\n"
      "the checkpoints (default: each run's latest), the generalist / specialist trade-off\n"
      "chart and a per-frame tracking-error heatmap over one clip. Evaluates with the first\n"
      "run's config unless --config is given.");
  flags.SetPositionals("RUN", &runs, "run folders");
  flags.AddString("o", &out, "output HTML file", true);
  flags.AddRepeated("checkpoint", &checkpoints,
                    "LABEL=CKPT to evaluate (repeatable; default RUN/checkpoints/latest.rgmtw)");
  flags.AddInt("seeds", &seeds, "evaluation seeds (default eval.num_seeds)");
  flags.AddString("sets", &sets_run,
                  "run folder whose run.db holds D_m / D_c (default: the first run with them)");
  flags.AddString("heatmap-motion", &heatmap,
                  "motion of the heatmap clip (default: the first challenging clip)");
  flags.AddInt("threads", &threads, "evaluation threads (default: all cores)");
  flags.AddBool("no-videos", &no_videos, "leave out the videos of the best and the worst clip");
  flags.AddDouble("video-seconds", &video_seconds,
                  "seconds of each clip in the videos (default 4)");
  flags.AddString("config", &config_path,
                  "run config for the evaluation (default RUN/config.textproto of the first run)");
  flags.AddRepeated("set", &sets, "override one config field");
  if (auto rc = ParseOrExit(flags, args, "report")) return *rc;
  if (runs.empty() && checkpoints.empty()) {
    std::cerr << "rgmt report: give at least one run folder (see rgmt report --help)\n";
    return kExitBadInput;
  }
  if (config_path.empty() && !runs.empty() &&
      std::filesystem::exists(runs.front() + "/config.textproto")) {
    config_path = runs.front() + "/config.textproto";
  }
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt report: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  ReportOptions o;
  o.runs = runs;
  o.out = out;
  o.config = *cfg;
  o.seeds = static_cast<int>(seeds);
  o.threads = static_cast<int>(threads);
  o.videos = !no_videos;
  o.video_seconds = video_seconds;
  o.heatmap_motion = heatmap;
  if (!sets_run.empty()) o.sets_db = sets_run + "/run.db";
  for (const std::string& c : checkpoints) {
    const size_t eq = c.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == c.size()) {
      std::cerr << "rgmt report: --checkpoint (" << c << ") must be LABEL=CKPT\n";
      return kExitBadInput;
    }
    o.checkpoints.push_back({c.substr(0, eq), c.substr(eq + 1)});
  }
  const Status s = WriteReport(o);
  if (!s.ok()) {
    std::cerr << "rgmt report: " << s.message() << "\n";
    return s.code() == StatusCode::kInternal || s.code() == StatusCode::kUnavailable
               ? kExitFailure
               : kExitBadInput;
  }
  std::cout << "wrote " << out << "\n";
  return kExitOk;
}

}  // namespace rgmt::deploy
