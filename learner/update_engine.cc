#include "learner/update_engine.h"

#include "learner/ppo_learner.h"

namespace rgmt::learner {

StatusOr<std::unique_ptr<UpdateEngine>> MakeUpdateEngine(const LearnerOptions& options) {
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<PpoLearner> ppo, PpoLearner::Create(options));
  return std::unique_ptr<UpdateEngine>(std::move(ppo));
}

}  // namespace rgmt::learner
