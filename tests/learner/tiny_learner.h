// A tiny PpoLearner and synthetic rollouts for the learner's tests (ppo_learner_test,
// learner_ranks_test and its MPI probe).
#ifndef RGMT_TESTS_LEARNER_TINY_LEARNER_H_
#define RGMT_TESTS_LEARNER_TINY_LEARNER_H_

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

#include "learner/ppo_learner.h"

namespace rgmt::learner::tiny {

inline constexpr int kEnvs = 6, kHorizon = 8, kCritic = 12;
inline const std::vector<double> kProbs = {0.4, 0.3, 0.2, 0.1};

nn::PolicyIo TinyIo();
config::RunConfig TinyConfig(config::Variant variant);
LearnerOptions TinyOptions(config::Variant variant, int64_t inspect = -1, std::string path = "");
std::unique_ptr<PpoLearner> MakeLearner(config::Variant variant, int64_t inspect = -1,
                                        std::string path = "");
// A synthetic rollout from `l`'s policy: random observations, actions sampled from the
// policy, rewards correlated with the action, some failures and time-outs; envs >= kEnvs - 2
// consolidate.
void FillRollout(PpoLearner* l, uint64_t seed, Eigen::MatrixXf* last_critic);

}  // namespace rgmt::learner::tiny

#endif  // RGMT_TESTS_LEARNER_TINY_LEARNER_H_
