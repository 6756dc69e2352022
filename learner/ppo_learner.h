// The learner's update: PPO (Table "Architecture and Optimization Hyperparameters") with PACE
// (Algorithm "PACE") and STAR (Sec. "STAR") as the run's variant selects. The caller fills
// storage() with one rollout of E envs x horizon steps (values may be left zero: actors hold
// no critic, the learner evaluates it here) and calls Update once per rollout.
//
// One update:
//   1. V(s_t) and V(s_T) from the critic; GAE (time-outs and divergences bootstrapped).
//   2. PACE: rho = N_A / (N_A + N_C) over *valid* transitions, rho_bar, lambda_con. A
//      transition is valid when its fragment (the env's run of transitions inside the
//      rollout, cut at terminations) does not end in a failure: early terminations on
//      challenging motions are what shrink the acquisition side's useful experience, while
//      an auto-resetting env stores a transition every step whatever happens.
//   3. Advantages: STAR's H / E normalisation and pool, or one normalisation over the
//      acquisition transitions.
//   4. num_epochs x num_mini_batches steps of Adam on
//        L = L_ppo(acq) + c_v L_value(acq) - c_e H + lambda_con L_con(cons),
//      gradient-norm clipped; the learning rate follows the adaptive-KL schedule.
// Deterministic: the same storage, tables and state give the same bits for any thread count.
#ifndef RGMT_LEARNER_PPO_LEARNER_H_
#define RGMT_LEARNER_PPO_LEARNER_H_

#include <Eigen/Core>

#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "common/nn/adam.h"
#include "common/nn/critic.h"
#include "common/nn/network_io.h"
#include "common/nn/parallel.h"
#include "common/nn/policy.h"
#include "common/nn/weights_io.h"
#include "common/util/status.h"
#include "learner/adaptive_kl.h"
#include "learner/pace.h"
#include "learner/rollout_storage.h"
#include "learner/star.h"
#include "learner/update_engine.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

// Today's UpdateEngine (update_engine.h): the file comment's update on the CPU.
class PpoLearner final : public UpdateEngine {
 public:
  // Builds the actor, critic and optimizers for `options` (errors: config, variant).
  static StatusOr<std::unique_ptr<PpoLearner>> Create(const LearnerOptions& options);

  RolloutStorage& storage() override { return storage_; }
  // Resizes the storage to `num_envs` envs (>= 1) when it holds another count: a distributed
  // batch has as many envs as the actors alive when it was assembled. Allocates only on a
  // change; the storage is then empty.
  void SetNumEnvs(int num_envs) override;
  const nn::Policy& policy() const override { return *policy_; }
  nn::Policy& policy() { return *policy_; }
  const nn::Critic& critic() const override { return *critic_; }
  const VariantSettings& settings() const { return settings_; }
  // Updates done so far; the weights' version is this count.
  int64_t version() const override { return version_; }
  double learning_rate() const { return schedule_.lr(); }
  double rho_bar() const { return weight_.rho_bar(); }

  // Stage II: copies pi_base (and its critic when present) from `base` and freezes a copy of
  // the actor as pi_ref for L_con. Errors name `source` (another network config, sizes).
  Status InitFromBase(const nn::WeightsFile& base, const std::string& source) override;

  // One update on the filled storage. `last_critic_obs` (critic_dim x E) is the state after
  // the last step; `acq_bin_probs` the acquisition sampling table (B values) that STAR turns
  // into w_t = B p_{b_t}.
  UpdateStats Update(const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs,
                     std::span<const double> acq_bin_probs) override;

  // The learner's whole state: actor, critic, Adam moments, version, schedule and PACE
  // state, and (Stage II) pi_ref.
  nn::WeightsFile Checkpoint() const override;
  // Restores Checkpoint(); nothing changes on error.
  Status Restore(const nn::WeightsFile& file, const std::string& source) override;

  // Folds the rollout in storage() into the running input statistics and writes them into
  // the actor's and critic's normalisation (no-op with empirical_normalization off). Update
  // calls it after its gradient steps, so the rollout's stored log-probabilities stay those
  // of the policy being updated and the next rollout runs with the new statistics.
  void UpdateInputNormalization();

 private:
  struct ChunkStats;
  class UpdateTimer;
  struct UpdatePlan;

  // Stage II: running statistics that go on from the base's normalisation, as if it came
  // from `count` samples.
  void MomentsFromNetworks(double count);

  // Update's steps, in the order of the file comment.
  // 1. Values of the storage and of `last_critic_obs`, then GAE.
  void ValuesAndGae(const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs, UpdateStats* st);
  // 2. PACE's counts over valid transitions; returns lambda_con (0 without consolidation envs).
  double PaceWeight(UpdateStats* st);
  // 3. Role indices and STAR's plan (or the plain advantage normalisation); pi_ref's actions on
  //    the consolidation states when L_con applies.
  void PlanMiniBatches(std::span<const double> acq_bin_probs, UpdatePlan* plan, UpdateStats* st);
  void ConsolidationTargets(UpdatePlan* plan);
  // 4. One epoch of mini-batch steps: the acquisition loss's gradients (returns the batch's KL
  //    to the acting policy), L_con's, then clipping, the adaptive rate and Adam.
  void RunEpoch(int epoch, std::mt19937_64* rng, UpdatePlan* plan, UpdateTimer* timer,
                UpdateStats* st);
  double AcquisitionGradients(const std::vector<int32_t>& ia, UpdatePlan* plan, UpdateTimer* timer,
                              UpdateStats* st);
  void ConsolidationGradients(const std::vector<int32_t>& ic, UpdatePlan* plan, UpdateTimer* timer,
                              UpdateStats* st);
  void OptimizerStep(bool has_acquisition, double kl, UpdatePlan* plan);
  // The per-slot sums of every rank (no-op on one process).
  void SumOverRanks(std::vector<ChunkStats>* cs) const;
  // 5. Means over the steps, explained variance; the inspection file.
  void Summarize(const UpdatePlan& plan, UpdateStats* st) const;
  void WriteInspection(const UpdatePlan& plan, const UpdateStats& st) const;

  explicit PpoLearner(const LearnerOptions& options, VariantSettings settings);

  LearnerOptions options_;
  VariantSettings settings_;
  RolloutStorage storage_;
  std::unique_ptr<nn::Policy> policy_;
  std::unique_ptr<nn::Policy> reference_;  // pi_ref (Stage II), frozen
  std::unique_ptr<nn::Critic> critic_;
  std::unique_ptr<nn::Adam> actor_adam_, critic_adam_;
  AdaptiveKlSchedule schedule_;
  ConsolidationWeight weight_;
  nn::ParallelOptions parallel_;
  // Kept across updates: their buffers are sized once, not reallocated every mini-batch.
  nn::Policy::Workspace policy_ws_, consolidation_ws_, reference_ws_;
  nn::Critic::Workspace critic_ws_;
  nn::RunningMoments actor_moments_, critic_moments_;
  int64_t version_ = 0;
};

// 1 for every transition whose fragment does not end in a failure (see the file comment).
std::vector<uint8_t> ValidTransitions(const RolloutStorage& storage);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_PPO_LEARNER_H_
