#include "deploy/analysis/eval_table.h"

#include <algorithm>
#include <memory>

#include "common/metrics/metrics.h"
#include "common/store/run_db.h"

namespace rgmt::deploy {

StatusOr<ClipSets> ReadClipSets(const std::string& run_dir) {
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<store::RunDb> db,
                        store::RunDb::Open(run_dir + "/run.db", store::Mode::kReadOnly));
  ClipSets sets;
  auto motions = db->ListMotions();
  auto rows = db->ListClips();
  if (!motions.ok() || !rows.ok()) return sets;
  std::map<int64_t, std::string> names;
  for (const auto& m : *motions) names[m.id] = m.name;
  for (const auto& r : *rows) sets[{names[r.motion_id], r.clip_index}] = store::ClipSetName(r.set);
  return sets;
}

std::vector<motion::ClipRef> EvaluableClips(const motion::MotionLibrary& library) {
  std::vector<motion::ClipRef> clips;
  for (const motion::ClipRef& c : motion::AllClips(library)) {
    if (c.num_frames >= 2) clips.push_back(c);
  }
  return clips;
}

namespace {

std::map<std::string, std::vector<eval::RolloutResult>> Groups(
    const motion::MotionLibrary& library, const std::vector<motion::ClipRef>& clips,
    const std::vector<eval::RolloutResult>& results, const ClipSets& sets) {
  std::map<std::string, int> clips_of_motion;
  for (const motion::ClipRef& c : clips) ++clips_of_motion[library.motions(c.motion).name()];
  std::map<std::string, std::vector<eval::RolloutResult>> groups;
  for (const eval::RolloutResult& r : results) {
    const motion::ClipRef& c = clips[r.clip];
    const motion::Motion& m = library.motions(c.motion);
    const std::string clip_name =
        "clip:" + m.name() +
        (clips_of_motion[m.name()] > 1 ? "#" + std::to_string(c.clip) : std::string());
    for (const std::string& g : {std::string("all"), "source:" + m.source(), clip_name})
      groups[g].push_back(r);
    if (auto it = sets.find({m.name(), c.clip}); it != sets.end())
      groups["set:" + it->second].push_back(r);
  }
  return groups;
}

}  // namespace

store::Table EvaluationTable(const motion::MotionLibrary& library,
                             const std::vector<motion::ClipRef>& clips,
                             const std::vector<eval::RolloutResult>& results,
                             const ClipSets& sets) {
  store::Table t;
  t.columns = {"group",   "rollouts", "success_pct", "success_std", "mpjpe_mm",    "mpjpe_std",
               "dvel_mm", "dvel_std", "dacc_mm",     "dacc_std",    "survived_pct"};
  t.kinds.assign(t.columns.size(), store::ColumnKind::kNumber);
  t.kinds[0] = store::ColumnKind::kText;
  for (const auto& [name, rs] : Groups(library, clips, results, sets)) {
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
  return t;
}

}  // namespace rgmt::deploy
