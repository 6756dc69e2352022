// `rgmt eval`'s table: evaluation rollouts grouped (overall, per source, per stratification
// set, per clip), each group's metrics as mean and std over seeds, and survived_pct.
#ifndef RGMT_DEPLOY_ANALYSIS_EVAL_TABLE_H_
#define RGMT_DEPLOY_ANALYSIS_EVAL_TABLE_H_

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "common/eval/evaluate.h"
#include "common/motion/library.h"
#include "common/store/format.h"
#include "common/util/status.h"

namespace rgmt::deploy {

// A clip's stratification set ("D_m", "D_c", ...) by (motion name, clip index).
using ClipSets = std::map<std::pair<std::string, int>, std::string>;

// The sets RUN_DIR/run.db assigns (empty when it holds none); an unreadable database is an
// error naming it.
StatusOr<ClipSets> ReadClipSets(const std::string& run_dir);

// The clips of `library` an evaluation rolls out: every clip of at least 2 frames.
std::vector<motion::ClipRef> EvaluableClips(const motion::MotionLibrary& library);

// One row per group of `results` (rollouts of `clips`, indexed by RolloutResult::clip):
// "all", "source:<source>", "set:<set>" (clips that `sets` names) and "clip:<motion>[#k]"
// (#k when the motion has several clips). Columns: group, rollouts, success, MPJPE, d_vel
// and d_acc as mean and std over seeds (eval::SummarizeOverSeeds), and survived_pct, the mean
// share of each clip's frames reached before failing.
store::Table EvaluationTable(const motion::MotionLibrary& library,
                             const std::vector<motion::ClipRef>& clips,
                             const std::vector<eval::RolloutResult>& results, const ClipSets& sets);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ANALYSIS_EVAL_TABLE_H_
