#include "common/motion/synthetic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "common/motion/csv_reader.h"
#include "common/sim/model.h"
#include "common/util/files.h"

namespace rgmt::motion {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.81;  // m/s^2
constexpr int kNq = sim::kNq;

// Joint indices (sim::kJointNames order).
constexpr int kHipPitch[2] = {0, 6};
constexpr int kKnee[2] = {3, 9};
constexpr int kAnklePitch[2] = {4, 10};
constexpr int kWaistYaw = 12;
constexpr int kShoulderPitch[2] = {15, 22};
constexpr int kElbow[2] = {18, 25};

// 0 -> 1 with zero slope at both ends; clamped outside [0, 1].
double Ease(double u) { return 0.5 - 0.5 * std::cos(kPi * std::clamp(u, 0.0, 1.0)); }

// A value eased between keyframes (t, v) in time order; constant outside the first and last.
double Keyed(std::initializer_list<std::array<double, 2>> keys, double t) {
  const std::array<double, 2>* prev = keys.begin();
  if (t <= (*prev)[0]) return (*prev)[1];
  for (const std::array<double, 2>& k : keys) {
    if (t <= k[0])
      return (*prev)[1] + (k[1] - (*prev)[1]) * Ease((t - (*prev)[0]) / (k[0] - (*prev)[0]));
    prev = &k;
  }
  return (*prev)[1];
}

// Cubic Hermite from (p0, slope v0) at tau = 0 to (p1, slope v1) at tau = T.
double Hermite(double p0, double v0, double p1, double v1, double T, double tau) {
  const double s = std::clamp(tau / T, 0.0, 1.0);
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * T * v0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * T * v1;
}

// What a synthetic motion prescribes at one instant; the leg joints follow by IK.
struct FrameSpec {
  double base_dx = 0;            // base x offset from the default (m)
  double base_dz = 0;            // base height offset from kDefaultBaseHeight (m)
  double base_pitch = 0;         // base pitch about world y (rad, + leans forward)
  double foot_lift[2] = {0, 0};  // left, right foot height above the ground level (m)
  std::array<double, sim::kNumJoints> joints = sim::kDefaultPose;  // non-leg joints used as is
};

using MotionFn = std::function<FrameSpec(double t)>;

// Solves hip pitch, knee and ankle pitch of each leg so that the foot body origin sits at its
// default-pose x and at ground level + lift, with the sole at its default-pose pitch (all
// three joints turn about the world y axis while hip roll / yaw and ankle roll are 0, so the
// foot pitch is the base pitch plus their sum).
class LegSolver {
 public:
  explicit LegSolver(const mjModel* m) : m_(m), d_(sim::MakeData(m)) {
    for (int s = 0; s < 2; ++s) foot_id_[s] = mj_name2id(m, mjOBJ_BODY, sim::kFootBodies[s]);
    sim::SetDefaultPose(m, d_.get());
    for (int s = 0; s < 2; ++s) {
      foot_x_[s] = d_->xpos[3 * foot_id_[s]];
      ground_z_[s] = d_->xpos[3 * foot_id_[s] + 2];
      chain_[s] = sim::kDefaultPose[kHipPitch[s]] + sim::kDefaultPose[kKnee[s]] +
                  sim::kDefaultPose[kAnklePitch[s]];
    }
  }

  // Solves both legs in `qpos` (base and other joints already set; the leg joints are the
  // start guess). kInternal if a foot target is out of reach.
  Status Solve(double base_pitch, const double lift[2], double* qpos) {
    for (int s = 0; s < 2; ++s) {
      const double target[2] = {foot_x_[s], ground_z_[s] + lift[s]};
      const double miss = SolveLeg(s, target, chain_[s] - base_pitch, qpos);
      if (miss > 1e-6) {
        return InternalError(std::string("leg IK for ") + sim::kFootBodies[s] +
                             " did not converge (" + std::to_string(miss) + " m off)");
      }
    }
    return OkStatus();
  }

 private:
  // Damped Newton on (hip pitch, knee) with ankle pitch = sum - hip - knee, from the joints
  // in qpos; returns the remaining foot position error (m).
  double SolveLeg(int s, const double target[2], double sum, double* qpos) {
    double h = qpos[7 + kHipPitch[s]];
    double k = qpos[7 + kKnee[s]];
    double err[2];
    for (int it = 0; it < 60; ++it) {
      Residual(s, h, k, sum, target, qpos, err);
      if (std::hypot(err[0], err[1]) < 1e-9) break;
      // numeric Jacobian d(foot x, z) / d(h, k)
      constexpr double kEps = 1e-6;
      double eh[2], ek[2];
      Residual(s, h + kEps, k, sum, target, qpos, eh);
      Residual(s, h, k + kEps, sum, target, qpos, ek);
      const double j00 = (err[0] - eh[0]) / kEps, j01 = (err[0] - ek[0]) / kEps;
      const double j10 = (err[1] - eh[1]) / kEps, j11 = (err[1] - ek[1]) / kEps;
      // damped least squares: (J^T J + l I) dx = J^T err, steps of at most 0.2 rad
      constexpr double kDamping = 1e-8;
      const double a = j00 * j00 + j10 * j10 + kDamping, b = j00 * j01 + j10 * j11;
      const double c = j01 * j01 + j11 * j11 + kDamping;
      const double g0 = j00 * err[0] + j10 * err[1], g1 = j01 * err[0] + j11 * err[1];
      const double det = a * c - b * b;
      double dh = (c * g0 - b * g1) / det;
      double dk = (a * g1 - b * g0) / det;
      const double step = std::hypot(dh, dk);
      if (step > 0.2) {
        dh *= 0.2 / step;
        dk *= 0.2 / step;
      }
      h += dh;
      k += dk;
    }
    Residual(s, h, k, sum, target, qpos, err);
    return std::hypot(err[0], err[1]);
  }

  // Writes the leg joints of side s into qpos and returns target - foot (x, z).
  void Residual(int s, double h, double k, double sum, const double target[2], double* qpos,
                double err[2]) {
    qpos[7 + kHipPitch[s]] = h;
    qpos[7 + kKnee[s]] = k;
    qpos[7 + kAnklePitch[s]] = sum - h - k;
    mju_copy(d_->qpos, qpos, kNq);
    mj_kinematics(m_, d_.get());
    err[0] = target[0] - d_->xpos[3 * foot_id_[s]];
    err[1] = target[1] - d_->xpos[3 * foot_id_[s] + 2];
  }

  const mjModel* m_;
  sim::DataPtr d_;
  int foot_id_[2] = {0, 0};
  double foot_x_[2] = {0, 0};    // default-pose foot x (m)
  double ground_z_[2] = {0, 0};  // default-pose foot height: the ground level (m)
  double chain_[2] = {0, 0};     // default hip + knee + ankle pitch (rad)
};

// Samples `fn` at kSyntheticFps for duration_s and solves the legs of every frame.
StatusOr<SyntheticMotion> Build(const mjModel* m, LegSolver& solver, const std::string& name,
                                double duration_s, const MotionFn& fn) {
  SyntheticMotion out;
  out.name = name;
  const int n = static_cast<int>(std::lround(duration_s * kSyntheticFps));
  out.frames.num_frames = n;
  out.frames.values.resize(static_cast<size_t>(n) * kCsvColumns);
  std::array<double, kNq> qpos{};
  for (int j = 0; j < sim::kNumJoints; ++j) qpos[7 + j] = sim::kDefaultPose[j];
  for (int i = 0; i < n; ++i) {
    const FrameSpec spec = fn(i / kSyntheticFps);
    qpos[0] = spec.base_dx;
    qpos[1] = 0;
    qpos[2] = sim::kDefaultBaseHeight + spec.base_dz;
    const double quat[4] = {std::cos(spec.base_pitch / 2), 0, std::sin(spec.base_pitch / 2), 0};
    std::copy(quat, quat + 4, qpos.begin() + 3);
    for (int j = 0; j < sim::kNumJoints; ++j) {
      const bool leg = j == kHipPitch[0] || j == kHipPitch[1] || j == kKnee[0] || j == kKnee[1] ||
                       j == kAnklePitch[0] || j == kAnklePitch[1];
      if (!leg) qpos[7 + j] = spec.joints[j];
    }
    if (Status s = solver.Solve(spec.base_pitch, spec.foot_lift, qpos.data()); !s.ok()) {
      return s.WithPrefix(name + " frame " + std::to_string(i));
    }
    for (int j = 0; j < sim::kNumJoints; ++j) {
      const int id = j + 1;  // joint 0 is the free joint
      const double v = qpos[7 + j];
      if (v < m->jnt_range[2 * id] || v > m->jnt_range[2 * id + 1]) {
        return InternalError(name + " frame " + std::to_string(i) + ": " + sim::kJointNames[j] +
                             " (" + std::to_string(v) + ") leaves its range");
      }
    }
    double* f = out.frames.values.data() + static_cast<size_t>(i) * kCsvColumns;
    f[0] = qpos[0];
    f[1] = qpos[1];
    f[2] = qpos[2];
    f[3] = quat[1];  // CSV order x y z w
    f[4] = quat[2];
    f[5] = quat[3];
    f[6] = quat[0];
    std::copy(qpos.begin() + 7, qpos.end(), f + kCsvJointColumn);
  }
  return out;
}

FrameSpec Stand(double /*t*/) { return FrameSpec(); }

// One slow squat: the base drops 0.15 m, moves back and leans forward; arms reach forward.
FrameSpec Squat(double t) {
  FrameSpec s;
  const double b = t < 0.5 || t > 3.5 ? 0.0 : 0.5 - 0.5 * std::cos(2 * kPi * (t - 0.5) / 3.0);
  s.base_dz = -0.15 * b;
  s.base_dx = -0.03 * b;
  s.base_pitch = 0.25 * b;
  for (int side = 0; side < 2; ++side) {
    s.joints[kShoulderPitch[side]] = 0.2 - 0.9 * b;
    s.joints[kElbow[side]] = 0.6 - 0.3 * b;
  }
  return s;
}

// Five 1-s stepping cycles between 0.5 s and 5.5 s: each foot lifts 8 cm for 0.4 s while the
// opposite arm swings forward.
FrameSpec WalkInPlace(double t) {
  FrameSpec s;
  constexpr double kStart = 0.5, kEnd = 5.5, kPeriod = 1.0, kSwing = 0.4, kLift = 0.08;
  if (t >= kStart && t < kEnd) {
    const double p = std::fmod(t - kStart, kPeriod);
    for (int side = 0; side < 2; ++side) {
      const double u = (p - side * kPeriod / 2) / kSwing;
      if (u > 0 && u < 1) s.foot_lift[side] = kLift * (0.5 - 0.5 * std::cos(2 * kPi * u));
    }
  }
  const double amp = Ease((t - kStart) / 0.5) * Ease((kEnd - t) / 0.5);
  const double swing = 0.3 * amp * std::sin(2 * kPi * (t - kStart) / kPeriod);
  s.joints[kShoulderPitch[0]] = 0.2 + swing;  // left arm back while the left foot lifts
  s.joints[kShoulderPitch[1]] = 0.2 - swing;
  return s;
}

// Arms swing in opposition (0.7 rad, 2-s period) with a little counter-rotation of the waist.
FrameSpec ArmSwing(double t) {
  FrameSpec s;
  const double amp = Ease(t / 0.5) * Ease((4.0 - t) / 0.5);
  const double phase = std::sin(kPi * t);
  s.joints[kShoulderPitch[0]] = 0.2 + 0.7 * amp * phase;
  s.joints[kShoulderPitch[1]] = 0.2 - 0.7 * amp * phase;
  s.joints[kElbow[0]] = 0.6 - 0.3 * amp * phase;
  s.joints[kElbow[1]] = 0.6 + 0.3 * amp * phase;
  s.joints[kWaistYaw] = 0.15 * amp * phase;
  return s;
}

// Crouch, push off, a 0.3-s ballistic flight (apex ~11 cm) with the feet tucked, landing
// absorbed in a crouch, and stand up again.
FrameSpec SmallJump(double t) {
  FrameSpec s;
  constexpr double kCrouch = -0.12, kTakeoff = 0.02, kLand = -0.10;
  constexpr double kT0 = 0.6, kT1 = 1.0, kT2 = 1.25, kFlight = 0.3, kT4 = 1.9, kT5 = 2.5;
  constexpr double kT3 = kT2 + kFlight;
  constexpr double kV0 = kGravity * kFlight / 2;  // takeoff speed (m/s)
  constexpr double kTuck = 0.04;                  // feet drawn up at mid-flight (m)
  if (t < kT0) {
    s.base_dz = 0;
  } else if (t < kT1) {
    s.base_dz = kCrouch * Ease((t - kT0) / (kT1 - kT0));
  } else if (t < kT2) {
    s.base_dz = Hermite(kCrouch, 0, kTakeoff, kV0, kT2 - kT1, t - kT1);
  } else if (t < kT3) {
    const double tau = t - kT2;
    const double rise = kV0 * tau - 0.5 * kGravity * tau * tau;
    s.base_dz = kTakeoff + rise;
    const double lift = rise + kTuck * std::sin(kPi * tau / kFlight);
    s.foot_lift[0] = s.foot_lift[1] = lift;
  } else if (t < kT4) {
    s.base_dz = Hermite(kTakeoff, -kV0, kLand, 0, kT4 - kT3, t - kT3);
  } else {
    s.base_dz = kLand * (1 - Ease((t - kT4) / (kT5 - kT4)));
  }
  const double arm =
      Keyed({{kT0, 0.2}, {kT1, 0.8}, {kT2, -0.6}, {kT3, -0.3}, {kT4, 0.4}, {kT5, 0.2}}, t);
  for (int side = 0; side < 2; ++side) s.joints[kShoulderPitch[side]] = arm;
  return s;
}

}  // namespace

StatusOr<std::vector<SyntheticMotion>> GenerateShippedMotions(const mjModel* m) {
  RGMT_RETURN_IF_ERROR(sim::ValidateG1Layout(m));
  LegSolver solver(m);
  struct Spec {
    const char* name;
    double duration_s;
    MotionFn fn;
  };
  const Spec specs[] = {
      {"stand", 4.0, Stand},
      {"squat", 4.0, Squat},
      {"walk_in_place", 6.0, WalkInPlace},
      {"arm_swing", 4.0, ArmSwing},
      {"small_jump", 3.0, SmallJump},
  };
  std::vector<SyntheticMotion> out;
  for (const Spec& spec : specs) {
    RGMT_ASSIGN_OR_RETURN(SyntheticMotion motion,
                          Build(m, solver, spec.name, spec.duration_s, spec.fn));
    out.push_back(std::move(motion));
  }
  return out;
}

StatusOr<std::vector<std::string>> WriteSyntheticMotions(
    const std::vector<SyntheticMotion>& motions, const std::string& dir) {
  RGMT_RETURN_IF_ERROR(MakeDirs(dir));
  std::vector<std::string> paths;
  for (const SyntheticMotion& motion : motions) {
    const std::string path = dir + "/" + motion.name + ".csv";
    RGMT_RETURN_IF_ERROR(WriteFileAtomic(path, FormatMotionCsv(motion.frames)));
    paths.push_back(path);
  }
  return paths;
}

}  // namespace rgmt::motion
