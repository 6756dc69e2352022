// `rgmt stratify` and `rgmt eval`: the steps between and after the training stages.
#include <cmath>
#include <iostream>
#include <map>

#include "common/config/config.h"
#include "common/eval/evaluate.h"
#include "common/metrics/metrics.h"
#include "common/motion/library.h"
#include "common/nn/network_io.h"
#include "common/store/format.h"
#include "common/store/run_db.h"
#include "common/util/flags.h"
#include "deploy/commands.h"
#include "deploy/stratify.h"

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
  std::vector<motion::ClipRef> clips;
  for (const motion::ClipRef& c : motion::AllClips(*library)) {
    if (c.num_frames >= 2) clips.push_back(c);
  }
  // Sets from the run database, by (motion name, clip index).
  std::map<std::pair<std::string, int>, std::string> set_of;
  if (!run_dir.empty()) {
    StatusOr<std::unique_ptr<store::RunDb>> db =
        store::RunDb::Open(run_dir + "/run.db", store::Mode::kReadOnly);
    if (!db.ok()) {
      std::cerr << "rgmt eval: " << db.status().message() << "\n";
      return kExitBadInput;
    }
    auto motions = (*db)->ListMotions();
    auto rows = (*db)->ListClips();
    if (motions.ok() && rows.ok()) {
      std::map<int64_t, std::string> names;
      for (const auto& m : *motions) names[m.id] = m.name;
      for (const auto& r : *rows)
        set_of[{names[r.motion_id], r.clip_index}] = store::ClipSetName(r.set);
    }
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
  // Groups: overall, per source, per set, per clip; each summarised per seed, then mean +- std.
  std::map<std::string, int> clips_of_motion;
  for (const motion::ClipRef& c : clips) ++clips_of_motion[library->motions(c.motion).name()];
  std::map<std::string, std::vector<eval::RolloutResult>> groups;
  for (const eval::RolloutResult& r : *results) {
    const motion::ClipRef& c = clips[r.clip];
    const motion::Motion& m = library->motions(c.motion);
    const std::string clip_name =
        "clip:" + m.name() +
        (clips_of_motion[m.name()] > 1 ? "#" + std::to_string(c.clip) : std::string());
    for (const std::string& g : {std::string("all"), "source:" + m.source(), clip_name})
      groups[g].push_back(r);
    if (auto it = set_of.find({m.name(), c.clip}); it != set_of.end())
      groups["set:" + it->second].push_back(r);
  }
  store::Table t;
  t.columns = {"group",   "rollouts", "success_pct", "success_std", "mpjpe_mm",    "mpjpe_std",
               "dvel_mm", "dvel_std", "dacc_mm",     "dacc_std",    "survived_pct"};
  t.kinds.assign(t.columns.size(), store::ColumnKind::kNumber);
  t.kinds[0] = store::ColumnKind::kText;
  for (const auto& [name, rs] : groups) {
    const eval::SeedSpread g = eval::SummarizeOverSeeds(rs);
    double survived = 0;  // mean share of the clip's frames reached
    for (const eval::RolloutResult& r : rs) {
      survived +=
          static_cast<double>(r.metrics.frames) / std::max(1, clips[r.clip].num_frames) / rs.size();
    }
    const metrics::MeanStd &a = g.success, &b = g.mpjpe, &c = g.dvel, &d = g.dacc;
    t.rows.push_back({name, store::NumberCell(g.rollouts), store::NumberCell(a.mean, 4),
                      store::NumberCell(a.std, 4), store::NumberCell(b.mean, 4),
                      store::NumberCell(b.std, 4), store::NumberCell(c.mean, 4),
                      store::NumberCell(c.std, 4), store::NumberCell(d.mean, 4),
                      store::NumberCell(d.std, 4), store::NumberCell(100.0 * survived, 4)});
  }
  std::cout << store::FormatTable(t, *fmt);
  return kExitOk;
}

}  // namespace rgmt::deploy
