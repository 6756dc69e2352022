#include "learner/rollout_storage.h"

#include <algorithm>

#include "common/util/status.h"

namespace rgmt::learner {
namespace {

// Aborts unless `m` is rows x cols; `name` says which field.
void CheckShape(const MatrixView& m, Eigen::Index rows, Eigen::Index cols, const char* name) {
  RGMT_CHECK(m.rows() == rows && m.cols() == cols)
      << name << " is " << m.rows() << " x " << m.cols() << ", want " << rows << " x " << cols;
}

template <typename T>
void CopyInto(std::span<const T> src, size_t n, std::vector<T>& dst, size_t offset,
              const char* name) {
  RGMT_CHECK(src.size() == n) << name << " has " << src.size() << " entries, want " << n;
  std::copy(src.begin(), src.end(), dst.begin() + static_cast<std::ptrdiff_t>(offset));
}

}  // namespace

RolloutStorage::RolloutStorage(int num_envs, int horizon, int obs_dim, int critic_dim,
                               int action_dim)
    : num_envs_(num_envs), horizon_(horizon) {
  RGMT_CHECK(num_envs >= 1 && horizon >= 1 && obs_dim >= 1 && critic_dim >= 1 && action_dim >= 1)
      << "num_envs " << num_envs << ", horizon " << horizon << ", obs_dim " << obs_dim
      << ", critic_dim " << critic_dim << ", action_dim " << action_dim << " must be >= 1";
  const Eigen::Index n = static_cast<Eigen::Index>(num_envs) * horizon;
  actor_obs_.setZero(obs_dim, n);
  critic_obs_.setZero(critic_dim, n);
  actions_.setZero(action_dim, n);
  action_mean_.setZero(action_dim, n);
  action_std_.setOnes(action_dim, n);
  log_prob_.setZero(n);
  values_.setZero(n);
  rewards_.setZero(n);
  failure_.assign(n, 0);
  timeout_.assign(n, 0);
  diverged_.assign(n, 0);
  roles_.assign(n, static_cast<uint8_t>(Role::kAcquisition));
  clips_.assign(n, 0);
  bins_.assign(n, 0);
  policy_versions_.assign(n, 0);
  last_values_.setZero(num_envs);
  advantages_.setZero(n);
  returns_.setZero(n);
  normalized_advantages_.setZero(n);
  step_written_.assign(horizon, 0);
}

void RolloutStorage::Add(int step, const StepBatch& batch) { AddEnvs(step, 0, batch); }

void RolloutStorage::AddEnvs(int step, int env_offset, const StepBatch& batch) {
  RGMT_CHECK(step >= 0 && step < horizon_) << "step " << step << " outside [0, " << horizon_ << ")";
  const Eigen::Index e = batch.actor_obs.cols();
  RGMT_CHECK(env_offset >= 0 && e >= 1 && env_offset + e <= num_envs_)
      << "envs [" << env_offset << ", " << env_offset + e << ") outside [0, " << num_envs_ << ")";
  CheckShape(batch.actor_obs, actor_obs_.rows(), e, "actor_obs");
  CheckShape(batch.critic_obs, critic_obs_.rows(), e, "critic_obs");
  CheckShape(batch.actions, actions_.rows(), e, "actions");
  CheckShape(batch.action_mean, actions_.rows(), e, "action_mean");
  CheckShape(batch.action_std, actions_.rows(), e, "action_std");
  RGMT_CHECK(batch.log_prob.size() == e)
      << "log_prob has " << batch.log_prob.size() << " entries, want " << e;
  RGMT_CHECK(batch.value.size() == e)
      << "value has " << batch.value.size() << " entries, want " << e;
  RGMT_CHECK(batch.reward.size() == e)
      << "reward has " << batch.reward.size() << " entries, want " << e;
  const Eigen::Index first = static_cast<Eigen::Index>(step) * num_envs_ + env_offset;
  actor_obs_.middleCols(first, e) = batch.actor_obs;
  critic_obs_.middleCols(first, e) = batch.critic_obs;
  actions_.middleCols(first, e) = batch.actions;
  action_mean_.middleCols(first, e) = batch.action_mean;
  action_std_.middleCols(first, e) = batch.action_std;
  log_prob_.segment(first, e) = batch.log_prob;
  values_.segment(first, e) = batch.value;
  rewards_.segment(first, e) = batch.reward;
  const auto n = static_cast<size_t>(e);
  const auto offset = static_cast<size_t>(first);
  CopyInto(batch.failure, n, failure_, offset, "failure");
  CopyInto(batch.timeout, n, timeout_, offset, "timeout");
  CopyInto(batch.diverged, n, diverged_, offset, "diverged");
  CopyInto(batch.role, n, roles_, offset, "role");
  CopyInto(batch.clip, n, clips_, offset, "clip");
  CopyInto(batch.bin, n, bins_, offset, "bin");
  CopyInto(batch.policy_version, n, policy_versions_, offset, "policy_version");
  for (size_t i = offset; i < offset + n; ++i) {
    RGMT_CHECK(roles_[i] <= static_cast<uint8_t>(Role::kConsolidation))
        << "role " << static_cast<int>(roles_[i]) << " of env " << (i - offset + env_offset)
        << " is not a Role";
  }
  const int before = step_written_[step];
  step_written_[step] = std::min(num_envs_, before + static_cast<int>(e));
  if (before < num_envs_ && step_written_[step] == num_envs_) ++steps_written_;
}

void RolloutStorage::SetLastValues(const VectorView& last_values) {
  RGMT_CHECK(last_values.size() == num_envs_)
      << "last_values has " << last_values.size() << " entries, want " << num_envs_;
  last_values_ = last_values;
  last_values_set_ = true;
}

void RolloutStorage::Clear() {
  std::fill(step_written_.begin(), step_written_.end(), 0);
  steps_written_ = 0;
  last_values_set_ = false;
}

std::vector<int32_t> RolloutStorage::RoleIndices(Role role) const {
  std::vector<int32_t> out;
  const auto r = static_cast<uint8_t>(role);
  for (size_t i = 0; i < roles_.size(); ++i) {
    if (roles_[i] == r) out.push_back(static_cast<int32_t>(i));
  }
  return out;
}

std::vector<std::span<std::byte>> RolloutStorage::InputBuffers() {
  auto bytes = [](auto* data, size_t n) {
    return std::span<std::byte>(reinterpret_cast<std::byte*>(data), n * sizeof(*data));
  };
  std::vector<std::span<std::byte>> out;
  for (Eigen::MatrixXf* m : {&actor_obs_, &critic_obs_, &actions_, &action_mean_, &action_std_}) {
    out.push_back(bytes(m->data(), static_cast<size_t>(m->size())));
  }
  for (Eigen::VectorXf* v : {&log_prob_, &values_, &rewards_})
    out.push_back(bytes(v->data(), static_cast<size_t>(v->size())));
  for (std::vector<uint8_t>* v : {&failure_, &timeout_, &diverged_, &roles_})
    out.push_back(bytes(v->data(), v->size()));
  for (std::vector<int32_t>* v : {&clips_, &bins_}) out.push_back(bytes(v->data(), v->size()));
  out.push_back(bytes(policy_versions_.data(), policy_versions_.size()));
  return out;
}

void RolloutStorage::MarkStepsWritten() {
  std::fill(step_written_.begin(), step_written_.end(), num_envs_);
  steps_written_ = horizon_;
}

}  // namespace rgmt::learner
