// The STAR explanation of one update as JSON (for "inspect update"), hand-written: no JSON
// library. Numbers print in the shortest form that round-trips; NaN and infinities as null.
//
// Shape: {"num_envs", "horizon", "options": {...}, "groups": {"high"|"easy": {"count",
// "mean", "std"}}, "transitions": {"index", "env", "step", "bin", "w", "raw_advantage",
// "group" ("H"/"E"), "normalized_advantage", "fragment"} (parallel arrays over D),
// "fragments": [{"id", "env", "first_step", "last_step", "length", "ends_episode", "eta",
// "kept", "scores": [{"bin", "q", "count", "rank", "kept"}]}], "bins": [{"bin", "num_pairs",
// "k", "kept_fragments"}], "pool": {"size", "indices", "weights"}, "mini_batches":
// [{"epoch", "index", "size", "num_from_pool", "indices", "from_pool"}]}.
#ifndef RGMT_LEARNER_STAR_JSON_H_
#define RGMT_LEARNER_STAR_JSON_H_

#include <span>
#include <string>

#include "learner/minibatch.h"
#include "learner/star.h"

namespace rgmt::learner {

// Serialises `plan` and the mini-batches built from it (may be empty) as one JSON object.
std::string StarPlanToJson(const StarPlan& plan, std::span<const MiniBatch> mini_batches = {});

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_STAR_JSON_H_
