#include "common/env/randomization.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/env/layout.h"

namespace rgmt::env {
namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

double Symmetric(std::mt19937_64& rng, double r) { return r > 0 ? Uniform(rng, -r, r) : 0.0; }

}  // namespace

double RampStrength(const config::RandomizationConfig& config, int64_t version) {
  if (config.ramp_updates() <= 0) return 1.0;
  return std::clamp(static_cast<double>(version) / config.ramp_updates(), 0.0, 1.0);
}

config::RandomizationConfig ScaledRandomization(const config::RandomizationConfig& config,
                                                double strength) {
  if (strength >= 1.0) return config;
  const double k = std::clamp(strength, 0.0, 1.0);
  config::RandomizationConfig c = config;
  auto about_one = [k](double v) { return 1.0 + k * (v - 1.0); };
  c.set_friction_min(about_one(c.friction_min()));
  c.set_friction_max(about_one(c.friction_max()));
  c.set_motor_strength_min(about_one(c.motor_strength_min()));
  c.set_motor_strength_max(about_one(c.motor_strength_max()));
  c.set_pd_gain_scale_min(about_one(c.pd_gain_scale_min()));
  c.set_pd_gain_scale_max(about_one(c.pd_gain_scale_max()));
  c.set_armature_scale_min(about_one(c.armature_scale_min()));
  c.set_armature_scale_max(about_one(c.armature_scale_max()));
  c.set_added_base_mass_min_kg(k * c.added_base_mass_min_kg());
  c.set_added_base_mass_max_kg(k * c.added_base_mass_max_kg());
  c.set_base_com_offset_x_m(k * c.base_com_offset_x_m());
  c.set_base_com_offset_yz_m(k * c.base_com_offset_yz_m());
  c.set_motor_zero_offset_rad(k * c.motor_zero_offset_rad());
  c.set_push_linear_xy_mps(k * c.push_linear_xy_mps());
  c.set_push_linear_z_mps(k * c.push_linear_z_mps());
  c.set_push_angular_rp_radps(k * c.push_angular_rp_radps());
  c.set_push_angular_yaw_radps(k * c.push_angular_yaw_radps());
  c.set_noise_gravity(k * c.noise_gravity());
  c.set_noise_angular_velocity_radps(k * c.noise_angular_velocity_radps());
  c.set_noise_joint_position_rad(k * c.noise_joint_position_rad());
  c.set_noise_joint_velocity_radps(k * c.noise_joint_velocity_radps());
  c.set_command_linear_velocity_mps(k * c.command_linear_velocity_mps());
  c.set_command_linear_velocity_z_mps(k * c.command_linear_velocity_z_mps());
  c.set_command_angular_velocity_radps(k * c.command_angular_velocity_radps());
  c.set_command_gravity(k * c.command_gravity());
  c.set_command_joint_pose_rad(k * c.command_joint_pose_rad());
  return c;
}

Randomizer::Randomizer(const config::RandomizationConfig& config, const mjModel* nominal)
    : config_(config), nominal_(nominal) {
  pelvis_ = mj_name2id(nominal, mjOBJ_BODY, "pelvis");
}

void Randomizer::SampleEpisode(std::mt19937_64& rng, bool enabled, mjModel* m,
                               EpisodeDynamics* out) const {
  const config::RandomizationConfig& c = config_;
  const bool on = enabled && c.enabled();
  EpisodeDynamics e;
  if (on && c.friction()) e.friction = Uniform(rng, c.friction_min(), c.friction_max());
  if (on && c.added_base_mass())
    e.added_base_mass_kg = Uniform(rng, c.added_base_mass_min_kg(), c.added_base_mass_max_kg());
  if (on && c.base_com_offset()) {
    e.com_offset = {Symmetric(rng, c.base_com_offset_x_m()),
                    Symmetric(rng, c.base_com_offset_yz_m()),
                    Symmetric(rng, c.base_com_offset_yz_m())};
  }
  for (int j = 0; j < sim::kNumJoints; ++j) {
    if (on && c.motor_strength())
      e.motor_strength[j] = Uniform(rng, c.motor_strength_min(), c.motor_strength_max());
    if (on && c.pd_gain_scale()) {
      e.kp_scale[j] = Uniform(rng, c.pd_gain_scale_min(), c.pd_gain_scale_max());
      e.kd_scale[j] = Uniform(rng, c.pd_gain_scale_min(), c.pd_gain_scale_max());
    }
    if (on && c.motor_zero_offset()) e.zero_offset[j] = Symmetric(rng, c.motor_zero_offset_rad());
    if (on && c.armature_scale())
      e.armature_scale[j] = Uniform(rng, c.armature_scale_min(), c.armature_scale_max());
  }
  // Write into the model copy, always from the nominal values.
  for (int g = 0; g < m->ngeom; ++g) {
    m->geom_friction[3 * g] = on && c.friction() ? e.friction : nominal_->geom_friction[3 * g];
  }
  m->body_mass[pelvis_] = nominal_->body_mass[pelvis_] + e.added_base_mass_kg;
  for (int k = 0; k < 3; ++k)
    m->body_ipos[3 * pelvis_ + k] = nominal_->body_ipos[3 * pelvis_ + k] + e.com_offset[k];
  for (int j = 0; j < sim::kNumJoints; ++j) {
    m->dof_armature[6 + j] = nominal_->dof_armature[6 + j] * e.armature_scale[j];
    // Actuator j drives joint j (sim::ValidateG1Layout); a stronger motor needs the wider
    // range, or MuJoCo clamps the torque back at the nominal effort.
    for (int k = 0; k < 2; ++k)
      m->actuator_ctrlrange[2 * j + k] =
          nominal_->actuator_ctrlrange[2 * j + k] * e.motor_strength[j];
    for (int k = 0; k < 2; ++k)
      m->actuator_forcerange[2 * j + k] =
          nominal_->actuator_forcerange[2 * j + k] * e.motor_strength[j];
  }
  *out = e;
}

double Randomizer::NextPushInterval(std::mt19937_64& rng, bool enabled) const {
  if (!enabled || !config_.enabled() || !config_.push())
    return std::numeric_limits<double>::infinity();
  return Uniform(rng, config_.push_interval_min_s(), config_.push_interval_max_s());
}

void Randomizer::ApplyPush(std::mt19937_64& rng, mjData* d) const {
  const config::RandomizationConfig& c = config_;
  d->qvel[0] += Symmetric(rng, c.push_linear_xy_mps());
  d->qvel[1] += Symmetric(rng, c.push_linear_xy_mps());
  d->qvel[2] += Symmetric(rng, c.push_linear_z_mps());
  d->qvel[3] += Symmetric(rng, c.push_angular_rp_radps());
  d->qvel[4] += Symmetric(rng, c.push_angular_rp_radps());
  d->qvel[5] += Symmetric(rng, c.push_angular_yaw_radps());
}

void Randomizer::AddObservationNoise(std::mt19937_64& rng, float* prop) const {
  const config::RandomizationConfig& c = config_;
  for (int k = 0; k < 3; ++k) {
    prop[kPropGravity + k] += static_cast<float>(Symmetric(rng, c.noise_gravity()));
    prop[kPropAngVel + k] += static_cast<float>(Symmetric(rng, c.noise_angular_velocity_radps()));
  }
  for (int j = 0; j < sim::kNumJoints; ++j) {
    prop[kPropJointPos + j] += static_cast<float>(Symmetric(rng, c.noise_joint_position_rad()));
    prop[kPropJointVel + j] += static_cast<float>(Symmetric(rng, c.noise_joint_velocity_radps()));
  }
}

void Randomizer::PerturbToken(std::mt19937_64& rng, float* token) const {
  const config::RandomizationConfig& c = config_;
  for (int k = 0; k < 3; ++k) {
    token[kTokenLinVel + k] += static_cast<float>(Symmetric(rng, c.command_linear_velocity_mps()));
    token[kTokenAngVel + k] +=
        static_cast<float>(Symmetric(rng, c.command_angular_velocity_radps()));
    token[kTokenGravity + k] += static_cast<float>(Symmetric(rng, c.command_gravity()));
  }
  for (int j = 0; j < sim::kNumJoints; ++j) {
    token[kTokenJointPos + j] += static_cast<float>(Symmetric(rng, c.command_joint_pose_rad()));
  }
}

void Randomizer::PerturbStartState(std::mt19937_64& rng, const double* lower, const double* upper,
                                   double* qpos, double* qvel) const {
  const config::RandomizationConfig& c = config_;
  for (int k = 0; k < 2; ++k) qvel[k] += Symmetric(rng, c.command_linear_velocity_mps());
  qvel[2] += Symmetric(rng, c.command_linear_velocity_z_mps());
  for (int k = 3; k < 6; ++k) qvel[k] += Symmetric(rng, c.command_angular_velocity_radps());
  if (c.command_gravity() > 0) {
    // A tilt of angle a about a horizontal world axis moves the projected gravity by
    // 2 sin(a / 2) ~ a.
    const double heading = Uniform(rng, 0.0, 2.0 * M_PI);
    const double axis[3] = {std::cos(heading), std::sin(heading), 0.0};
    double tilt[4], out[4];
    mju_axisAngle2Quat(tilt, axis, Uniform(rng, 0.0, c.command_gravity()));
    mju_mulQuat(out, tilt, qpos + 3);
    mju_normalize4(out);
    for (int k = 0; k < 4; ++k) qpos[3 + k] = out[k];
  }
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double q = qpos[7 + j];
    const double moved = q + Symmetric(rng, c.command_joint_pose_rad());
    qpos[7 + j] = std::clamp(moved, std::min(q, lower[j]), std::max(q, upper[j]));
  }
}

}  // namespace rgmt::env
