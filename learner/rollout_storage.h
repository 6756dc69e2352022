// The on-policy rollout buffer: E envs x T steps of transitions, preallocated once.
// Layout is time-major: transition i = step * num_envs + env, so one step's batch is a
// contiguous block of E columns (features x E) and the whole buffer is features x (T * E).
#ifndef RGMT_LEARNER_ROLLOUT_STORAGE_H_
#define RGMT_LEARNER_ROLLOUT_STORAGE_H_

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace rgmt::learner {

// Which PACE role an env plays (Sec. "Environment Allocation"); stored as uint8_t.
enum class Role : uint8_t {
  kAcquisition = 0,    // PPO on the acquisition motion set
  kConsolidation = 1,  // L_con against pi_ref on D_m
};

// Column-major features x E views (an Eigen matrix, a Map or a block binds without a copy).
using MatrixView = Eigen::Ref<const Eigen::MatrixXf>;
// E values; binds a column, a strided row (e.g. a 1 x E critic output) or a vector, no copy.
using VectorView = Eigen::Ref<const Eigen::VectorXf, 0, Eigen::InnerStride<>>;

// One step of E envs, as produced by the actor after env.Step(). Every field is required.
struct StepBatch {
  MatrixView actor_obs;               // obs_dim x E: observation the action was taken on
  MatrixView critic_obs;              // critic_dim x E: privileged observation of the same state
  MatrixView actions;                 // action_dim x E: sampled actions
  MatrixView action_mean;             // action_dim x E: policy mean at collection
  MatrixView action_std;              // action_dim x E: policy std at collection
  VectorView log_prob;                // E: log pi_old(a | s)
  VectorView value;                   // E: V(s) at collection
  VectorView reward;                  // E: reward of the transition (before any bootstrap)
  std::span<const uint8_t> failure;   // E: 1 = episode failed here (terminal, no bootstrap)
  std::span<const uint8_t> timeout;   // E: 1 = episode hit its time limit here
  std::span<const uint8_t> diverged;  // E: 1 = simulation diverged and was reset here
  std::span<const uint8_t> role;      // E: Role as uint8_t
  std::span<const int32_t> clip;      // E: motion clip id of the reference
  std::span<const int32_t> bin;       // E: global bin index into the sampling table
  std::span<const int64_t> policy_version;  // E: version of the weights that acted
};

// Preallocated rollout storage. Add() copies into existing buffers and never allocates.
// Not thread-safe: one writer, readers after the rollout is complete.
class RolloutStorage {
 public:
  // Aborts (RGMT_CHECK) unless every size is >= 1.
  RolloutStorage(int num_envs, int horizon, int obs_dim, int critic_dim, int action_dim);

  // Writes step `step` (0 <= step < horizon) for all envs; aborts on any shape mismatch.
  // Rewriting a step overwrites it.
  void Add(int step, const StepBatch& batch);
  // Writes step `step` for the envs [env_offset, env_offset + n), n = the batch's columns
  // (one actor's share); a step is complete once every env was written. Aborts on a shape
  // mismatch or a range outside [0, num_envs).
  void AddEnvs(int step, int env_offset, const StepBatch& batch);
  // Sets V(s_T) of every env, the bootstrap of the last step (E values).
  void SetLastValues(const VectorView& last_values);
  // Forgets which steps were written (buffers keep their memory and contents).
  void Clear();
  // True when every step and the last values were written since construction / Clear().
  bool complete() const { return steps_written_ == horizon_ && last_values_set_; }

  int num_envs() const { return num_envs_; }
  int horizon() const { return horizon_; }
  int size() const { return num_envs_ * horizon_; }
  int obs_dim() const { return static_cast<int>(actor_obs_.rows()); }
  int critic_dim() const { return static_cast<int>(critic_obs_.rows()); }
  int action_dim() const { return static_cast<int>(actions_.rows()); }
  // Transition index of (step, env), and its inverse.
  int Index(int step, int env) const { return step * num_envs_ + env; }
  int StepOf(int index) const { return index / num_envs_; }
  int EnvOf(int index) const { return index % num_envs_; }

  // Whole-buffer views, features x size() (column i = transition i).
  const Eigen::MatrixXf& actor_obs() const { return actor_obs_; }
  const Eigen::MatrixXf& critic_obs() const { return critic_obs_; }
  const Eigen::MatrixXf& actions() const { return actions_; }
  const Eigen::MatrixXf& action_mean() const { return action_mean_; }
  const Eigen::MatrixXf& action_std() const { return action_std_; }
  // Per-transition scalars, size() entries each.
  std::span<const float> log_prob() const { return Span(log_prob_); }
  std::span<const float> values() const { return Span(values_); }
  std::span<const float> rewards() const { return Span(rewards_); }
  std::span<const uint8_t> failure() const { return failure_; }
  std::span<const uint8_t> timeout() const { return timeout_; }
  std::span<const uint8_t> diverged() const { return diverged_; }
  std::span<const uint8_t> roles() const { return roles_; }
  std::span<const int32_t> clips() const { return clips_; }
  std::span<const int32_t> bins() const { return bins_; }
  std::span<const int64_t> policy_versions() const { return policy_versions_; }
  // V(s_T) per env (num_envs entries).
  std::span<const float> last_values() const { return Span(last_values_); }

  // Outputs of the update, preallocated here so GAE and STAR write without allocating.
  // V(s_t) per transition, writable: a learner that evaluates its critic on the stored
  // critic observations (actors hold no critic) fills them before GAE.
  std::span<float> mutable_values() { return MutableSpan(values_); }
  std::span<float> advantages() { return MutableSpan(advantages_); }
  std::span<float> returns() { return MutableSpan(returns_); }
  std::span<float> normalized_advantages() { return MutableSpan(normalized_advantages_); }
  std::span<const float> advantages() const { return Span(advantages_); }
  std::span<const float> returns() const { return Span(returns_); }
  std::span<const float> normalized_advantages() const { return Span(normalized_advantages_); }

  // Every buffer Add / AddEnvs writes, as raw bytes in a fixed order: a copy of a filled
  // rollout into another process's storage of the same shape (the learner's MPI ranks).
  std::vector<std::span<std::byte>> InputBuffers();
  // Marks every step written, after InputBuffers() were filled from a complete rollout.
  void MarkStepsWritten();

  // Ascending transition indices whose role is `role` (allocates: once per update).
  std::vector<int32_t> RoleIndices(Role role) const;

 private:
  static std::span<const float> Span(const Eigen::VectorXf& v) {
    return {v.data(), static_cast<size_t>(v.size())};
  }
  static std::span<float> MutableSpan(Eigen::VectorXf& v) {
    return {v.data(), static_cast<size_t>(v.size())};
  }

  int num_envs_;
  int horizon_;
  Eigen::MatrixXf actor_obs_;
  Eigen::MatrixXf critic_obs_;
  Eigen::MatrixXf actions_;
  Eigen::MatrixXf action_mean_;
  Eigen::MatrixXf action_std_;
  Eigen::VectorXf log_prob_;
  Eigen::VectorXf values_;
  Eigen::VectorXf rewards_;
  std::vector<uint8_t> failure_;
  std::vector<uint8_t> timeout_;
  std::vector<uint8_t> diverged_;
  std::vector<uint8_t> roles_;
  std::vector<int32_t> clips_;
  std::vector<int32_t> bins_;
  std::vector<int64_t> policy_versions_;
  Eigen::VectorXf last_values_;
  Eigen::VectorXf advantages_;
  Eigen::VectorXf returns_;
  Eigen::VectorXf normalized_advantages_;
  std::vector<int> step_written_;  // envs written per step
  int steps_written_ = 0;
  bool last_values_set_ = false;
};

}  // namespace rgmt::learner

#endif  // RGMT_LEARNER_ROLLOUT_STORAGE_H_
