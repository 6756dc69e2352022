// The learner's compute seam: what LearnerService and LearnerRanks hold, so the update can
// run elsewhere (another device, another precision, another library) without forking the
// service. One engine owns a rollout storage, the actor and critic with their optimizers,
// and the schedules; each Update consumes one filled rollout. PpoLearner (ppo_learner.h) is
// today's engine: PPO + PACE + STAR on the CPU, with the products of runtime.gemm_backend.
//
// Contract of every engine: deterministic for a given storage, tables and state (the same
// bits for any thread count and, with ranks, any rank count); Checkpoint() / Restore()
// round-trip its whole state; the policy's weights after version() updates are what the
// actors receive as that version.
#ifndef RGMT_LEARNER_UPDATE_ENGINE_H_
#define RGMT_LEARNER_UPDATE_ENGINE_H_

#include <Eigen/Core>

#include <memory>
#include <span>
#include <string>

#include "common/nn/critic.h"
#include "common/nn/parallel.h"
#include "common/nn/policy.h"
#include "common/nn/weights_io.h"
#include "common/util/status.h"
#include "learner/rollout_storage.h"
#include "proto/config.pb.h"

namespace rgmt::learner {

struct LearnerOptions {
  config::RunConfig config;      // ppo, pace, star, policy, variant, runtime.threads, seed
  nn::PolicyIo io;               // the actor's observation layout
  int critic_dim = 0;            // privileged observation size
  int num_envs = 0;              // E, all actors together
  int num_acquisition_bins = 1;  // B of the acquisition sampling table (STAR's w = B p)
  // Writes the update's internals as JSON to inspect_path at update inspect_update (-1: never).
  int64_t inspect_update = -1;
  std::string inspect_path;
  // The learner's data-parallel ranks (learner_ranks.h), which must each run this Update on
  // the same storage; nullptr = one process. Not owned.
  nn::SlotGroup* group = nullptr;
};

// Everything a practitioner watches, per update.
struct UpdateStats {
  int64_t update = 0;      // 1-based count of updates done
  double policy_loss = 0;  // clipped surrogate, mean over mini-batches
  double value_loss = 0;
  double entropy = 0;        // per-sample Gaussian entropy
  double kl = 0;             // mean KL(old || new) over mini-batches
  double learning_rate = 0;  // after the schedule
  double clip_fraction = 0;  // |r - 1| > clip share of acquisition samples
  double explained_variance = 0;
  double grad_norm = 0;  // mean pre-clip global norm
  double l_con = 0;      // consolidation loss (0 without consolidation samples)
  double lambda_con = 0;
  double rho = 0, rho_bar = 0;
  int64_t acquisition_samples = 0, consolidation_samples = 0;
  int64_t valid_acquisition = 0, valid_consolidation = 0;
  int64_t failures = 0, timeouts = 0, diverged = 0;
  double mean_advantage = 0, mean_return = 0, mean_value = 0;
  int64_t star_pool = 0;  // |P| (0 without STAR)
  double action_std = 0;  // mean exp(log_std)
  double mean_learning_rate =
      0;  // the adaptive schedule's rate averaged over the update's mini-batch steps
  // Where the update's wall time went (seconds): values, GAE, PACE, STAR and pi_ref's
  // actions; gathering mini-batch columns; forward + backward (incl. the slot sums);
  // gradient clipping + Adam; the input statistics; the whole update.
  double seconds_prepare = 0, seconds_gather = 0, seconds_forward_backward = 0,
         seconds_optimizer = 0;
  double seconds_normalization = 0, seconds_total = 0;
};

class UpdateEngine {
 public:
  virtual ~UpdateEngine() = default;

  // The rollout the next Update consumes (the caller fills it).
  virtual RolloutStorage& storage() = 0;
  // Resizes the storage to `num_envs` envs (>= 1) when it holds another count; the storage
  // is then empty.
  virtual void SetNumEnvs(int num_envs) = 0;
  // Updates done so far; the weights' version is this count.
  virtual int64_t version() const = 0;
  // The current actor (its params are what gets broadcast) and critic.
  virtual const nn::Policy& policy() const = 0;
  virtual const nn::Critic& critic() const = 0;

  // One update on the filled storage; see PpoLearner::Update for the arguments.
  virtual UpdateStats Update(const Eigen::Ref<const Eigen::MatrixXf>& last_critic_obs,
                             std::span<const double> acq_bin_probs) = 0;

  // Stage II: starts from pi_base in `base` (errors name `source`).
  virtual Status InitFromBase(const nn::WeightsFile& base, const std::string& source) = 0;
  // The engine's whole state, and its restore (nothing changes on error).
  virtual nn::WeightsFile Checkpoint() const = 0;
  virtual Status Restore(const nn::WeightsFile& file, const std::string& source) = 0;
};

// The engine `options.config` selects (today always PpoLearner); errors as PpoLearner::Create.
StatusOr<std::unique_ptr<UpdateEngine>> MakeUpdateEngine(const LearnerOptions& options);

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_UPDATE_ENGINE_H_
