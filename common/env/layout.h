// The observation layout of the tracking environment (Sec. "Control Interface"), the one
// place it is defined. Every vector is float32, one column per environment.
//
// Actor observation (deployable only), actor_dim = H*64 + H*29 + T*38 (1728 by default):
//   [0, H*64)              o_prop history, oldest first; the last 64 are o_t:
//                          o_prop = [g_proj (3), omega (3), q - q0 (29), qdot (29)] in the
//                          base (pelvis) frame; rad, rad/s
//   [H*64, H*64 + H*29)    previous actions a_{t-H} .. a_{t-1}, oldest first (raw policy
//                          outputs, before action scaling)
//   [.., actor_dim)        reference window, T = 2L + 1 tokens for frames t-L .. t+L
//                          (clamped to the clip), each g = [v_ref (3), omega_ref (3),
//                          g_ref (3), q_ref (29)]: the reference root's linear and angular
//                          velocity and the gravity direction in that frame's reference
//                          root frame, and the reference joint angles
// Critic observation (privileged), critic_dim = 64 + 29 + T*38 + 1 + 3 + 6 + 14*3 + 14*6 + 3:
//   o_t (64, noise-free) | a_{t-1} (29) | reference window (T*38, unperturbed) |
//   reference base height (1, m) | reference anchor position in the robot anchor frame (3) |
//   reference anchor orientation in the robot anchor frame (6: first two rotation-matrix
//   columns) | tracked body positions relative to the robot anchor, anchor frame (14*3) |
//   tracked body orientations relative to the anchor (14*6) | robot base linear velocity in
//   the base frame (3, m/s)
#ifndef RGMT_COMMON_ENV_LAYOUT_H_
#define RGMT_COMMON_ENV_LAYOUT_H_

#include "common/sim/model.h"

namespace rgmt::env {

inline constexpr int kPropDim = 64;
inline constexpr int kActionDim = sim::kNumJoints;  // 29
inline constexpr int kTokenDim = 38;

// Offsets inside o_prop.
inline constexpr int kPropGravity = 0;
inline constexpr int kPropAngVel = 3;
inline constexpr int kPropJointPos = 6;
inline constexpr int kPropJointVel = 6 + sim::kNumJoints;

// Offsets inside a reference token.
inline constexpr int kTokenLinVel = 0;
inline constexpr int kTokenAngVel = 3;
inline constexpr int kTokenGravity = 6;
inline constexpr int kTokenJointPos = 9;

struct ObsLayout {
  int history = 10;      // H
  int half_window = 10;  // L

  int tokens() const { return 2 * half_window + 1; }
  int prop_history_offset() const { return 0; }
  int action_history_offset() const { return history * kPropDim; }
  int ref_offset() const { return history * (kPropDim + kActionDim); }
  int actor_dim() const { return ref_offset() + tokens() * kTokenDim; }

  // Critic slots.
  int critic_prop() const { return 0; }
  int critic_action() const { return kPropDim; }
  int critic_ref() const { return kPropDim + kActionDim; }
  int critic_ref_height() const { return critic_ref() + tokens() * kTokenDim; }
  int critic_ref_anchor_pos() const { return critic_ref_height() + 1; }
  int critic_ref_anchor_ori() const { return critic_ref_anchor_pos() + 3; }
  int critic_body_pos() const { return critic_ref_anchor_ori() + 6; }
  int critic_body_ori() const { return critic_body_pos() + 3 * sim::kNumTracked; }
  int critic_base_lin_vel() const { return critic_body_ori() + 6 * sim::kNumTracked; }
  int critic_dim() const { return critic_base_lin_vel() + 3; }
};

}  // namespace rgmt::env

#endif  // RGMT_COMMON_ENV_LAYOUT_H_
