// `rgmt stratify` and `rgmt eval`: the steps between and after the training stages.
#include <iostream>
#include <utility>

#include "common/config/config.h"
#include "common/eval/evaluate.h"
#include "common/motion/library.h"
#include "common/nn/network_io.h"
#include "common/store/format.h"
#include "common/util/flags.h"
#include "deploy/analysis/eval_table.h"
#include "deploy/analysis/stratify.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {

int StratifyMain(const std::vector<std::string>& args) {
  std::string config_path, checkpoint, run_dir;
  std::vector<std::string> sets;
  int64_t threads = 0;
  FlagParser flags(
      "rgmt stratify --checkpoint CKPT --run-dir DIR [--config FILE] [--set path=value]...",
      "Rolls every clip out stratify.rollouts_per_clip (5) times with randomization from its\n"
      "first frame with pi_base and assigns completion >= stratify.mastered_threshold (80 %)\n"
      "to the mastered set D_m, the rest to the challenging set D_c (into DIR/run.db). Prints\n"
      "the paper's Role-Specific Motion Sets table and the sets' kinematic comparison.");
  flags.AddString("checkpoint", &checkpoint, "the Stage I checkpoint (pi_base)", true);
  flags.AddString("run-dir", &run_dir, "run folder whose run.db receives the sets", true);
  flags.AddString("config", &config_path, "run config (motions, env); default the embedded one");
  flags.AddRepeated("set", &sets, "override one config field");
  flags.AddInt("threads", &threads, "rollout threads (0 = all cores)");
  if (auto rc = ParseOrExit(flags, args, "stratify")) return *rc;
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt stratify: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  StatusOr<StratifyReport> report =
      Stratify({*cfg, checkpoint, run_dir, static_cast<int>(threads)});
  if (!report.ok()) {
    std::cerr << "rgmt stratify: " << report.status().message() << "\n";
    return ExitCodeFor(report.status());
  }
  std::cout << report->Table();
  return kExitOk;
}

int EvalMain(const std::vector<std::string>& args) {
  std::string config_path, checkpoint, run_dir, format = "table";
  std::vector<std::string> sets, libraries;
  int64_t seeds = -1, threads = 0;
  bool randomize = false, replay = false;
  FlagParser flags(
      "rgmt eval --checkpoint CKPT [--motions LIB]... [--seeds 5] [--format table|csv|json]",
      "Evaluates a policy with the paper's metrics: every clip is rolled out from its first\n"
      "frame to its end or to failure (root height deviation > 0.2 m) once per seed; prints\n"
      "success rate (%), MPJPE (mm), d_vel (mm/frame) and d_acc (mm/frame^2) as mean +- std\n"
      "over seeds, overall, per source, per clip and (with --run-dir) per stratification set,\n"
      "and survived_pct: the mean share of each clip's frames reached before failure.");
  flags.AddString("checkpoint", &checkpoint, "policy checkpoint or weights file", true);
  flags.AddRepeated("motions", &libraries,
                    "motion library file (default: the config's, or the shipped motions)");
  flags.AddString("config", &config_path, "run config (env, eval); default the embedded one");
  flags.AddRepeated("set", &sets, "override one config field");
  flags.AddInt("seeds", &seeds, "seeds (default eval.num_seeds = 5)");
  flags.AddString("format", &format, "table, csv or json");
  flags.AddString("run-dir", &run_dir, "a run folder whose run.db assigns clips to sets");
  flags.AddBool("randomize", &randomize, "domain randomization during evaluation");
  flags.AddBool("replay", &replay,
                "kinematic replay of the references instead of the policy (a pipeline check)");
  flags.AddInt("threads", &threads, "rollout threads (0 = all cores)");
  if (auto rc = ParseOrExit(flags, args, "eval")) return *rc;
  StatusOr<store::OutputFormat> fmt = store::ParseOutputFormat(format);
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!fmt.ok() || !cfg.ok()) {
    std::cerr << "rgmt eval: " << (!fmt.ok() ? fmt.status().message() : cfg.status().message())
              << "\n";
    return kExitBadInput;
  }
  config::MotionConfig mc = cfg->motions();
  if (!libraries.empty()) {
    mc.clear_library();
    for (const std::string& l : libraries) mc.add_library(l);
  }
  StatusOr<motion::MotionLibrary> lib = motion::LoadConfiguredLibrary(mc);
  StatusOr<std::unique_ptr<nn::Policy>> policy = nn::LoadPolicy(checkpoint);
  if (!lib.ok() || !policy.ok()) {
    std::cerr << "rgmt eval: " << (!lib.ok() ? lib.status().message() : policy.status().message())
              << "\n";
    return kExitBadInput;
  }
  auto library = std::make_shared<const motion::MotionLibrary>(std::move(lib).value());
  const std::vector<motion::ClipRef> clips = EvaluableClips(*library);
  ClipSets clip_sets;
  if (!run_dir.empty()) {
    StatusOr<ClipSets> read = ReadClipSets(run_dir);
    if (!read.ok()) {
      std::cerr << "rgmt eval: " << read.status().message() << "\n";
      return kExitBadInput;
    }
    clip_sets = std::move(read).value();
  }
  eval::EvalOptions eo = eval::EvalOptions::FromConfig(*cfg, static_cast<int>(seeds));
  eo.randomize = randomize || eo.randomize;
  eo.threads = static_cast<int>(threads);
  eo.kinematic_replay = replay;
  StatusOr<std::vector<eval::RolloutResult>> results =
      eval::EvaluateClips(**policy, library, clips, eo);
  if (!results.ok()) {
    std::cerr << "rgmt eval: " << results.status().message() << "\n";
    return ExitCodeFor(results.status());
  }
  const store::Table t = EvaluationTable(*library, clips, *results, clip_sets);
  std::cout << store::FormatTable(t, *fmt);
  return kExitOk;
}

}  // namespace rgmt::deploy
