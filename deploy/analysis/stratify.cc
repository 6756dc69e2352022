#include "deploy/analysis/stratify.h"

#include <cstdio>
#include <memory>

#include "common/eval/evaluate.h"
#include "common/motion/library.h"
#include "common/motion/stats.h"
#include "common/nn/network_io.h"
#include "common/nn/weights_io.h"
#include "common/store/run_db.h"
#include "common/util/files.h"

namespace rgmt::deploy {

StatusOr<StratifyReport> Stratify(const StratifyOptions& options) {
  const config::RunConfig& cfg = options.config;
  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib_value,
                        motion::LoadConfiguredLibrary(cfg.motions()));
  auto library = std::make_shared<const motion::MotionLibrary>(std::move(lib_value));
  RGMT_ASSIGN_OR_RETURN(nn::WeightsFile file, nn::ReadWeightsFile(options.checkpoint));
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<nn::Policy> policy, nn::LoadPolicy(options.checkpoint));
  const std::vector<motion::ClipRef> all = motion::AllClips(*library);
  const std::vector<motion::ClipStats> stats =
      motion::ComputeLibraryStats(*library, cfg.motions().airborne_height_m());
  std::vector<motion::ClipRef> rollable;
  std::vector<int> rollable_index;
  for (size_t i = 0; i < all.size(); ++i) {
    if (all[i].num_frames >= 2) {
      rollable.push_back(all[i]);
      rollable_index.push_back(static_cast<int>(i));
    }
  }
  eval::EvalOptions eo;
  eo.env = eval::EvalEnv(cfg);
  eo.randomize = true;
  eo.threads = options.threads;
  for (int s = 0; s < cfg.stratify().rollouts_per_clip(); ++s)
    eo.seeds.push_back(cfg.seed() * 7919 + s);
  RGMT_ASSIGN_OR_RETURN(std::vector<eval::RolloutResult> results,
                        eval::EvaluateClips(*policy, library, rollable, eo));

  StratifyReport report;
  report.policy_version = file.GetInt("learner.version").value_or(0);
  std::vector<double> completion(all.size(), 0.0);
  for (const eval::RolloutResult& r : results)
    completion[rollable_index[r.clip]] += r.metrics.success ? 1.0 : 0.0;
  RGMT_RETURN_IF_ERROR(MakeDirs(options.run_dir));
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<store::RunDb> db,
                        store::RunDb::Open(options.run_dir + "/run.db", store::Mode::kReadWrite));
  std::vector<store::MotionRow> motions;
  for (int m = 0; m < library->motions_size(); ++m) {
    const motion::Motion& mo = library->motions(m);
    motions.push_back({m, mo.name(), mo.source(), mo.fps(), mo.num_frames()});
  }
  RGMT_RETURN_IF_ERROR(db->UpsertMotions(motions));
  std::vector<store::ClipRow> rows;
  const double n = cfg.stratify().rollouts_per_clip();
  for (size_t i = 0; i < all.size(); ++i) {
    ClipStratum c;
    c.motion = stats[i].motion;
    c.source = stats[i].source;
    c.clip = stats[i].clip;
    c.duration_s = stats[i].duration_s;
    // A one-frame clip cannot be rolled out; it has nothing to train on either: challenging
    // by the rule (completion 0), and the trainer skips it.
    c.completion = all[i].num_frames >= 2 ? completion[i] / n : 0.0;
    c.mastered = c.completion >= cfg.stratify().mastered_threshold();
    c.root_lin_p99 = stats[i].root_lin_speed_p99;
    c.root_ang_p99 = stats[i].root_ang_speed_p99;
    c.joint_p99 = stats[i].joint_speed_p99;
    c.airborne = stats[i].airborne_ratio;
    report.clips.push_back(c);
    store::ClipRow row;
    row.id = static_cast<int64_t>(i);
    row.motion_id = all[i].motion;
    row.clip_index = all[i].clip;
    row.start_frame = all[i].start_frame;
    row.frames = all[i].num_frames;
    row.set = c.mastered ? store::ClipSet::kMastered : store::ClipSet::kChallenging;
    row.completion_rate = c.completion;
    row.evaluated_policy_version = report.policy_version;
    row.role = c.mastered ? "consolidation" : "acquisition";
    rows.push_back(row);
  }
  RGMT_RETURN_IF_ERROR(db->UpsertClips(rows));
  return report;
}

std::string StratifyReport::Table() const {
  std::string out;
  char line[256];
  double hours[2] = {0, 0};
  int counts[2] = {0, 0};
  std::vector<double> lin[2], ang[2], joint[2], air[2];
  for (const ClipStratum& c : clips) {
    const int k = c.mastered ? 0 : 1;
    hours[k] += c.duration_s / 3600.0;
    ++counts[k];
    lin[k].push_back(c.root_lin_p99);
    ang[k].push_back(c.root_ang_p99);
    joint[k].push_back(c.joint_p99);
    air[k].push_back(c.airborne);
  }
  out += "Role-Specific Motion Sets (policy version " + std::to_string(policy_version) + ")\n";
  std::snprintf(line, sizeof(line), "%-12s %-6s %6s %9s  %s\n", "Motion set", "Symbol", "Clips",
                "Hours", "Role");
  out += line;
  std::snprintf(line, sizeof(line), "%-12s %-6s %6d %9.4f  %s\n", "Mastered", "D_m", counts[0],
                hours[0], "Consolidation and broad coverage");
  out += line;
  std::snprintf(line, sizeof(line), "%-12s %-6s %6d %9.4f  %s\n", "Challenging", "D_c", counts[1],
                hours[1], "Highly dynamic acquisition");
  out += line;
  out += "\nKinematic comparison (median over clips of per-clip 99th percentiles)\n";
  std::snprintf(line, sizeof(line), "%-12s %14s %14s %14s %10s\n", "set", "root_v (m/s)",
                "root_w (rad/s)", "joint_v (rad/s)", "airborne");
  out += line;
  const char* names[2] = {"mastered", "challenging"};
  for (int k = 0; k < 2; ++k) {
    if (counts[k] == 0) {
      std::snprintf(line, sizeof(line), "%-12s %14s %14s %14s %10s\n", names[k], "-", "-", "-",
                    "-");
    } else {
      std::snprintf(line, sizeof(line), "%-12s %14.3f %14.3f %14.3f %10.3f\n", names[k],
                    motion::Percentile(lin[k], 50), motion::Percentile(ang[k], 50),
                    motion::Percentile(joint[k], 50), motion::Percentile(air[k], 50));
    }
    out += line;
  }
  out += "\nper clip:\n";
  std::snprintf(line, sizeof(line), "%-24s %-10s %4s %7s %10s %s\n", "motion", "source", "clip",
                "dur_s", "completion", "set");
  out += line;
  for (const ClipStratum& c : clips) {
    std::snprintf(line, sizeof(line), "%-24s %-10s %4d %7.2f %10.2f %s\n", c.motion.c_str(),
                  c.source.c_str(), c.clip, c.duration_s, c.completion,
                  c.mastered ? "mastered" : "challenging");
    out += line;
  }
  return out;
}

}  // namespace rgmt::deploy
