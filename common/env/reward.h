// The tracking reward (Table "Reward Components"), BeyondMimic style: five tracking terms
// exp(-err^2 / sigma^2) over the 14 tracked bodies and the torso anchor, four penalties.
// Every term is reported on its own; the reward is sum_i w_i term_i (times the policy step
// when reward.scale_by_step_dt).
#ifndef RGMT_COMMON_ENV_REWARD_H_
#define RGMT_COMMON_ENV_REWARD_H_

#include <array>
#include <string_view>

#include "common/sim/model.h"
#include "proto/config.pb.h"

namespace rgmt::env {

enum RewardTerm {
  kAnchorOrientation = 0,  // exp(-angle(q_anchor, q_anchor_ref)^2 / sigma^2)
  kBodyPosition,           // exp(-mean_b |p_b - p_b_ref_rel|^2 / sigma^2)
  kBodyOrientation,        // exp(-mean_b angle(q_b, q_b_ref_rel)^2 / sigma^2)
  kBodyLinearVelocity,     // exp(-mean_b |v_b - v_b_ref|^2 / sigma^2), world frame
  kBodyAngularVelocity,    // exp(-mean_b |w_b - w_b_ref|^2 / sigma^2), world frame
  kActionRate,             // |a_t - a_{t-1}|^2
  kJointLimit,             // sum_j excursion beyond the soft joint range (rad)
  kUndesiredContacts,      // bodies other than feet and wrists touching with force > F
  kFeetSlip,               // sum over feet in contact of |v_foot_xy| (m/s)
  kNumRewardTerms,
};

// One row per term, in RewardTerm order: the one list that the logs' names, the weights and
// kernel widths read from the config, the weighted sum and the names a TrajectoryChunk's
// term sums travel under follow. A tracking term is exp(-err^2 / sigma^2) (sigma != null);
// a penalty is its raw value (sigma == null).
struct RewardTermSpec {
  RewardTerm term;
  const char* name;  // "reward/<name>" in the logs; the chunks' term_names
  double (config::RewardConfig::*weight)() const;
  double (config::RewardConfig::*sigma)() const;
};
const std::array<RewardTermSpec, kNumRewardTerms>& RewardTerms();

// RewardTerms()[term].name, or "?" out of range.
const char* RewardTermName(int term);
// The term called `name`, or -1.
int RewardTermIndex(std::string_view name);
// Adds sums[i] to terms[RewardTermIndex(names[i])] (kNumRewardTerms values): term sums sent
// by name, so a sender with other or reordered terms is never mislabelled. Returns how many
// names this build has no term for (skipped).
template <class Names, class Sums>
int AddTermsByName(const Names& names, const Sums& sums, double* terms) {
  int skipped = 0;
  for (int i = 0; i < static_cast<int>(names.size()) && i < static_cast<int>(sums.size()); ++i) {
    const int k = RewardTermIndex(names[i]);
    if (k < 0)
      ++skipped;
    else
      terms[k] += sums[i];
  }
  return skipped;
}

// Poses and velocities of the tracked bodies (sim::kTrackedBodies order), world frame.
struct BodyState {
  std::array<std::array<double, 3>, sim::kNumTracked> pos;
  std::array<std::array<double, 4>, sim::kNumTracked> quat;     // wxyz
  std::array<std::array<double, 3>, sim::kNumTracked> lin_vel;  // m/s
  std::array<std::array<double, 3>, sim::kNumTracked> ang_vel;  // rad/s
};

// Index of the anchor (torso_link) in sim::kTrackedBodies.
int AnchorIndex();

// The reference bodies re-expressed around the robot's anchor: the yaw of the robot anchor
// relative to the reference anchor and the robot anchor's horizontal position, keeping the
// reference heights (BeyondMimic's "relative body" targets).
void RelativeReference(const BodyState& robot, const BodyState& ref, BodyState* relative);

struct RewardInputs {
  const BodyState* robot = nullptr;
  const BodyState* ref = nullptr;
  const double* action = nullptr;       // 29, this step's raw action
  const double* prev_action = nullptr;  // 29
  const double* joint_pos = nullptr;    // 29 true joint angles (rad)
  const double* soft_lower = nullptr;   // 29 soft limits (rad)
  const double* soft_upper = nullptr;
  int undesired_contacts = 0;
  double feet_slip = 0;  // already summed over feet in contact (m/s)
};

// Computes every term into `terms` (kNumRewardTerms values, RewardTerms() order).
void ComputeRewardTerms(const RewardInputs& in, const config::RewardConfig& cfg, double* terms);

// sum_i w_i terms_i (* step_dt_s when cfg.scale_by_step_dt()).
double WeightedReward(const double* terms, const config::RewardConfig& cfg, double step_dt_s);

}  // namespace rgmt::env

#endif  // RGMT_COMMON_ENV_REWARD_H_
