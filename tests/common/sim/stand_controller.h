// Test-only standing controller for the G1: the env's joint PD and a minimal balance
// action. Used by tests/common/sim/model_test.cc and tests/bench/mj_step_bench.cc.
#ifndef RGMT_TESTS_COMMON_SIM_STAND_CONTROLLER_H_
#define RGMT_TESTS_COMMON_SIM_STAND_CONTROLLER_H_

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "common/sim/model.h"

namespace rgmt::sim_test {

using sim::kArmature;
using sim::kDefaultPose;
using sim::kEffortLimit;
using sim::kFootBodies;
using sim::kNumJoints;

// The PD of the env: Kp = J w^2, Kd = 2 * 2 * J w, w = 2 pi 10 Hz, J the armature.
struct PdGains {
  std::array<double, kNumJoints> kp{};
  std::array<double, kNumJoints> kd{};
};

inline PdGains BeyondMimicGains() {
  const double w = 2.0 * M_PI * 10.0;
  PdGains g;
  for (int i = 0; i < kNumJoints; ++i) {
    g.kp[i] = kArmature[i] * w * w;
    g.kd[i] = 2.0 * 2.0 * kArmature[i] * w;
  }
  return g;
}

// tau = Kp (target - q) - Kd qdot, clipped to the effort limit, written to ctrl.
inline void ApplyPd(const PdGains& g, const std::array<double, kNumJoints>& target, mjData* d) {
  for (int i = 0; i < kNumJoints; ++i) {
    const double tau = g.kp[i] * (target[i] - d->qpos[7 + i]) - g.kd[i] * d->qvel[6 + i];
    d->ctrl[i] = std::clamp(tau, -kEffortLimit[i], kEffortLimit[i]);
  }
}

// Feedback gains of BalanceAction: rad of PD target offset per rad of lean (or tilt) and
// per rad/s of its rate.
struct BalanceGains {
  double lean = 8.0;        // ankles, per rad of COM lean over the support reference
  double lean_rate = 2.0;   // ankles, per rad/s of that lean
  double torso = 2.0;       // waist, per rad of torso tilt
  double torso_rate = 0.2;  // waist, per rad/s of torso tilt
  double hip = 1.0;         // hips, per rad of pelvis tilt
  double hip_rate = 0.1;    // hips, per rad/s of pelvis tilt
  double com_ahead = 0.02;  // m, support reference ahead of the ankles along the feet
};

// Why the stand needs a balance action: held by the joint PD alone (a = 0) the G1 is
// statically unstable. Leaning about the ankle axis, gravity gives m g h ~ 219 N m/rad (33.7
// kg above the ankles) against 2 Kp_ankle = 57 N m/rad, and the torso (16.6 kg, COM 0.14 m
// above the waist) leans against waist and hips in series (~21 N m/rad for ~22). So with
// a = 0 it tips forward after ~1.3 s, as any faithful G1 with these gains would: balance
// is the policy's job. This minimal "policy" keeps the COM over the feet with the ankles, the
// torso upright with the waist and the pelvis upright with the hips, each offset within the
// env's action range (0.25 effort / Kp). It rides out pushes of ~4 N s, not much more.
class BalanceAction {
 public:
  BalanceAction(const mjModel* m, const PdGains& pd, const BalanceGains& gains = BalanceGains())
      : gains_(gains),
        torso_(sim::AnchorBodyId(m)),
        feet_{mj_name2id(m, mjOBJ_BODY, kFootBodies[0]),
              mj_name2id(m, mjOBJ_BODY, kFootBodies[1])} {
    for (int i = 0; i < kNumJoints; ++i) limit_[i] = 0.25 * kEffortLimit[i] / pd.kp[i];
  }

  // PD targets for the current state of `d` (after mj_forward or mj_step); call once a step.
  std::array<double, kNumJoints> Targets(const mjModel* m, const mjData* d) {
    double lean[2], lean_rate[2];
    Lean(m, d, lean, lean_rate);
    double torso[2], torso_rate[2], pelvis[2], pelvis_rate[2];
    Tilt(d, torso_, torso, torso_rate);
    Tilt(d, 1, pelvis, pelvis_rate);
    std::array<double, kNumJoints> q = kDefaultPose;
    for (int k = 0; k < 2; ++k) {  // k = 0 pitch, 1 roll
      const double ankle = gains_.lean * lean[k] + gains_.lean_rate * lean_rate[k];
      const double waist = -(gains_.torso * torso[k] + gains_.torso_rate * torso_rate[k]);
      const double hip = gains_.hip * pelvis[k] + gains_.hip_rate * pelvis_rate[k];
      Add(k == 0 ? 4 : 5, ankle, &q);    // left ankle pitch / roll
      Add(k == 0 ? 10 : 11, ankle, &q);  // right ankle pitch / roll
      Add(k == 0 ? 14 : 13, waist, &q);  // waist pitch / roll
      Add(k == 0 ? 0 : 1, hip, &q);      // left hip pitch / roll
      Add(k == 0 ? 6 : 7, hip, &q);      // right hip pitch / roll
    }
    return q;
  }

 private:
  // Lean (rad) of the line from the support reference (between the ankle roll joints,
  // com_ahead along the feet) to the whole-body COM, pitch about +y and roll about +x, and its
  // rate (rad/s) by finite difference.
  void Lean(const mjModel* m, const mjData* d, double lean[2], double rate[2]) {
    double ref[3];
    for (int k = 0; k < 3; ++k) {
      const double ankle = 0.5 * (d->xpos[3 * feet_[0] + k] + d->xpos[3 * feet_[1] + k]);
      const double foot_x = 0.5 * (d->xmat[9 * feet_[0] + 3 * k] + d->xmat[9 * feet_[1] + 3 * k]);
      ref[k] = ankle + gains_.com_ahead * foot_x;
    }
    const double* com = d->subtree_com + 3;  // of the pelvis subtree: the whole robot
    const double h = com[2] - ref[2];
    lean[0] = (com[0] - ref[0]) / h;
    lean[1] = -(com[1] - ref[1]) / h;
    for (int k = 0; k < 2; ++k) {
      rate[k] = has_last_ ? (lean[k] - last_lean_[k]) / m->opt.timestep : 0.0;
      last_lean_[k] = lean[k];
    }
    has_last_ = true;
  }

  // Tilt (rad) of `body`'s z axis from the vertical, pitch about +y and roll about +x, and its
  // world angular velocity about y and x (rad/s).
  static void Tilt(const mjData* d, int body, double tilt[2], double rate[2]) {
    const double* r = d->xmat + 9 * body;  // z axis is (r[2], r[5], r[8])
    const double* w = d->cvel + 6 * body;  // angular velocity first
    tilt[0] = std::atan2(r[2], r[8]);
    tilt[1] = std::atan2(-r[5], r[8]);
    rate[0] = w[1];
    rate[1] = w[0];
  }

  void Add(int i, double offset, std::array<double, kNumJoints>* q) const {
    (*q)[i] += std::clamp(offset, -limit_[i], limit_[i]);
  }

  BalanceGains gains_;
  int torso_;
  int feet_[2];
  std::array<double, kNumJoints> limit_{};
  bool has_last_ = false;
  double last_lean_[2] = {0.0, 0.0};
};

}  // namespace rgmt::sim_test

#endif  // RGMT_TESTS_COMMON_SIM_STAND_CONTROLLER_H_
