// The actor's work: step a BatchedEnv with the current policy for one horizon and record
// the trajectory (Sec. "PACE": each env has a fixed role). Inference only; values are the
// learner's business (actors hold no critic).
#ifndef RGMT_ACTOR_ROLLOUT_WORKER_H_
#define RGMT_ACTOR_ROLLOUT_WORKER_H_

#include <Eigen/Core>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "common/env/env.h"
#include "common/nn/policy.h"
#include "common/util/status.h"

namespace rgmt::actor {

// One horizon of E envs, time-major: transition t * E + e (column, or entry).
struct Trajectory {
  int num_envs = 0;
  int horizon = 0;
  int64_t policy_version = 0;
  Eigen::MatrixXf actor_obs, critic_obs;  // dim x (T*E): the state the action was taken on
  Eigen::MatrixXf actions, mean, std;     // 29 x (T*E)
  Eigen::VectorXf log_prob, reward;       // T*E
  std::vector<uint8_t> failure, timeout, diverged, role;
  std::vector<int32_t> clip, bin;           // of the role's clip set / bin layout
  Eigen::MatrixXf last_critic_obs;          // critic_dim x E: the state after the last step
  std::vector<env::EpisodeStats> episodes;  // episodes that ended during the horizon
  // Sums of the unweighted reward terms over the acquisition transitions, and their count.
  std::array<double, env::kNumRewardTerms> term_sum{};
  int64_t term_count = 0;

  // Sizes every buffer (keeps memory when the sizes repeat).
  void Resize(int envs, int steps, int obs_dim, int critic_dim, int action_dim);
};

struct WorkerOptions {
  env::EnvOptions env;  // E, roles, seeds, the env config
  int horizon = 24;     // steps per trajectory
  // When set, Collect adds the envs' count after each step (another thread may read it).
  std::atomic<int64_t>* steps_done = nullptr;
};

class RolloutWorker {
 public:
  // Builds the env and a copy of `policy_prototype`'s network (its config and io).
  static StatusOr<std::unique_ptr<RolloutWorker>> Create(
      const WorkerOptions& options, std::shared_ptr<const motion::MotionLibrary> library,
      std::vector<motion::ClipRef> acquisition_clips,
      std::vector<motion::ClipRef> consolidation_clips, const nn::Policy& policy_prototype);

  // Installs new weights (a flat parameter vector of the policy's size) and their version.
  void SetWeights(const Eigen::VectorXf& params, int64_t version);
  int64_t policy_version() const { return version_; }

  // Steps the envs `horizon` times with actions sampled from the policy and fills `out`.
  void Collect(Trajectory* out);

  env::BatchedEnv& env() { return *env_; }
  const env::BatchedEnv& env() const { return *env_; }
  // Wall seconds of Collect outside the env's Step, summed since Create.
  double inference_s() const { return inference_s_; }  // the policy's forward, sampling
  double record_s() const { return record_s_; }        // copies into the trajectory

 private:
  RolloutWorker() = default;

  WorkerOptions options_;
  std::unique_ptr<env::BatchedEnv> env_;
  std::unique_ptr<nn::Policy> policy_;
  std::mt19937_64 rng_;
  int64_t version_ = 0;
  double inference_s_ = 0, record_s_ = 0;
  Eigen::MatrixXf mean_, noise_, actions_;
  Eigen::VectorXf log_prob_;
};

}  // namespace rgmt::actor

#endif  // RGMT_ACTOR_ROLLOUT_WORKER_H_
