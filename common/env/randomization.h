// Domain randomization (Table "Domain-Randomization Ranges"), all 16 rows, each switchable:
// dynamics are resampled per episode into the environment's own mjModel copy; pushes happen
// at intervals drawn from the push range; observation noise is drawn uniformly every policy
// step (actor observation only); the command perturbation moves each episode's start state
// off the reference (RESET_STATE, the default) or, as a switch, corrupts the actor's
// reference tokens every step (PER_STEP_TOKENS).
#ifndef RGMT_COMMON_ENV_RANDOMIZATION_H_
#define RGMT_COMMON_ENV_RANDOMIZATION_H_

#include <mujoco/mujoco.h>

#include <array>
#include <random>
#include <vector>

#include "common/sim/model.h"
#include "proto/config.pb.h"

namespace rgmt::env {

// The dynamics of one episode as the controller sees them.
struct EpisodeDynamics {
  double friction = 1.0;               // sliding friction of every geom
  double added_base_mass_kg = 0;       // added to the pelvis
  std::array<double, 3> com_offset{};  // pelvis CoM shift (m)
  // Scales the PD torque and its limit (the actuator's ctrlrange in the model copy follows).
  std::array<double, sim::kNumJoints> motor_strength;
  std::array<double, sim::kNumJoints> kp_scale;
  std::array<double, sim::kNumJoints> kd_scale;
  std::array<double, sim::kNumJoints> zero_offset;  // encoder offset (rad)
  std::array<double, sim::kNumJoints> armature_scale;
  EpisodeDynamics() {
    motor_strength.fill(1);
    kp_scale.fill(1);
    kd_scale.fill(1);
    zero_offset.fill(0);
    armature_scale.fill(1);
  }
};

// The randomization's strength at policy `version` under ramp_updates (1 when it is 0).
double RampStrength(const config::RandomizationConfig& config, int64_t version);

// `config` with every range scaled about its nominal value by `strength` in [0, 1]: scales
// and friction toward 1, offsets, pushes, noise and the command perturbation toward 0 (push
// intervals stay). Strength 1 returns `config` itself.
config::RandomizationConfig ScaledRandomization(const config::RandomizationConfig& config,
                                                double strength);

class Randomizer {
 public:
  // `nominal` is the unrandomized model (not owned; outlives this object).
  Randomizer(const config::RandomizationConfig& config, const mjModel* nominal);

  // Draws an episode's dynamics (nominal where a row is off) and writes them into `m`, a
  // copy of the nominal model. `enabled` false gives the nominal dynamics.
  void SampleEpisode(std::mt19937_64& rng, bool enabled, mjModel* m, EpisodeDynamics* out) const;

  // Seconds until the next push (push row on), or a very large value when pushes are off.
  double NextPushInterval(std::mt19937_64& rng, bool enabled) const;
  // Adds a random base velocity change to d->qvel (world linear, body angular).
  void ApplyPush(std::mt19937_64& rng, mjData* d) const;

  // Adds uniform noise to an o_prop (64) in place.
  void AddObservationNoise(std::mt19937_64& rng, float* prop) const;
  // PER_STEP_TOKENS: adds the command perturbation to one reference token (38) in place.
  void PerturbToken(std::mt19937_64& rng, float* token) const;
  // RESET_STATE: moves an episode's start state (qpos 7 + 29, qvel 6 + 29 of the G1) off the
  // reference by the command-perturbation ranges: root linear velocity (world; x, y +-
  // command_linear_velocity_mps, z +- command_linear_velocity_z_mps) and angular velocity
  // (body) +- command_angular_velocity_radps, a root tilt about a random horizontal axis
  // of up to command_gravity rad (|delta g_proj| <= command_gravity), joint angles +-
  // command_joint_pose_rad kept inside [lower, upper] (a joint already outside stays put).
  void PerturbStartState(std::mt19937_64& rng, const double* lower, const double* upper,
                         double* qpos, double* qvel) const;

  bool observation_noise() const { return config_.enabled() && config_.observation_noise(); }
  bool command_perturbation() const { return config_.enabled() && config_.command_perturbation(); }
  bool per_step_token_perturbation() const {
    return command_perturbation() && config_.command_perturbation_mode() == config::PER_STEP_TOKENS;
  }
  bool reset_state_perturbation() const {
    return command_perturbation() && config_.command_perturbation_mode() == config::RESET_STATE;
  }
  const config::RandomizationConfig& config() const { return config_; }

 private:
  config::RandomizationConfig config_;
  const mjModel* nominal_;
  int pelvis_ = 1;
};

}  // namespace rgmt::env

#endif  // RGMT_COMMON_ENV_RANDOMIZATION_H_
