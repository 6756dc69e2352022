// Motion stratification (Sec. "Motion Stratification"): every clip (<= 10 s, cut at import)
// is rolled out rollouts_per_clip times with domain randomization from its first frame by
// pi_base; clips completed in >= mastered_threshold of the rollouts are mastered (D_m), the
// rest challenging (D_c). Results go into the run database's clips table.
#ifndef RGMT_DEPLOY_ANALYSIS_STRATIFY_H_
#define RGMT_DEPLOY_ANALYSIS_STRATIFY_H_

#include <string>
#include <vector>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

struct StratifyOptions {
  config::RunConfig config;  // motions, env, stratify section, seed
  std::string checkpoint;    // pi_base
  std::string run_dir;       // its run.db receives the sets
  int threads = 0;           // 0 = all cores
};

// One clip's outcome.
struct ClipStratum {
  std::string motion;
  std::string source;
  int clip = 0;
  double duration_s = 0;
  double completion = 0;  // successful rollouts / rollouts
  bool mastered = false;
  double root_lin_p99 = 0, root_ang_p99 = 0, joint_p99 = 0, airborne = 0;
};

struct StratifyReport {
  std::vector<ClipStratum> clips;
  int64_t policy_version = 0;
  // The paper's "Role-Specific Motion Sets" table and the kinematic comparison (median over
  // clips of the per-clip 99th percentiles), as text.
  std::string Table() const;
};

StatusOr<StratifyReport> Stratify(const StratifyOptions& options);

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_ANALYSIS_STRATIFY_H_
