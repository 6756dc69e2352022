// The batched tracking environment every actor steps (Sec. "Control Interface", "Reward
// Design", "Domain Randomization", "Adaptive Motion Sampling"; DESIGN.md section 3).
// One object holds E environments, each with its own mjModel copy (for randomization),
// mjData, role, RNG stream and episode; Step() advances all of them by one 50 Hz policy step
// (10 substeps of 2 ms with our PD at 500 Hz) and writes observations, rewards and done
// flags into preallocated buffers: no allocation per step. Finished environments reset at
// once; their observation columns then hold the new episode's first observation.
// Not thread-safe: one BatchedEnv per thread.
#ifndef RGMT_COMMON_ENV_ENV_H_
#define RGMT_COMMON_ENV_ENV_H_

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "common/env/layout.h"
#include "common/env/observation.h"
#include "common/env/randomization.h"
#include "common/env/reward.h"
#include "common/motion/motion_view.h"
#include "common/sim/model.h"
#include "common/sim/sampler.h"
#include "common/util/status.h"
#include "proto/config.pb.h"
#include "proto/motion.pb.h"

namespace rgmt::env {

enum class Role : uint8_t { kAcquisition = 0, kConsolidation = 1 };

// PD gains and action scale per joint from the armature (BeyondMimic): Kp = J w^2,
// Kd = 2 zeta J w, w = 2 pi f; scale = action_scale * effort / Kp.
struct PdGains {
  std::array<double, sim::kNumJoints> kp, kd, action_scale, effort;
  static PdGains FromConfig(const config::ControlConfig& control);
};

// What mj_resetData does for the G1 model, without clearing the whole stack arena (MBs of
// memset per episode): time, controls, activations, applied forces, warm start, warnings.
void ResetDynamicState(const mjModel* m, mjData* d);

struct EnvOptions {
  config::EnvConfig env;                 // control, observation, reward, termination, DR
  config::SamplingConfig sampling;       // bins and the adaptive sampler
  int num_envs = 1;                      // E, >= 1
  int num_consolidation = 0;             // the last ones consolidate, in [0, E]
  uint64_t seed = 1;                     // run seed
  int64_t first_env_index = 0;           // global index of env 0 (distinct RNG streams)
  bool randomize_consolidation = false;  // DR on consolidation envs (the paper: acquisition only)
  double randomization_strength = 1.0;   // of the first episodes (SetRandomizationStrength)
  // kInvalidArgument naming the field: "num_consolidation (5) must be in [0, num_envs (4)]".
  Status Validate() const;
};

// One finished episode, as reported to the coordinator.
struct EpisodeStats {
  int env = 0;
  Role role = Role::kAcquisition;
  int clip = 0;       // index into the role's clip set
  int start_bin = 0;  // bins of the role's BinLayout
  int end_bin = 0;
  bool failed = false;
  bool timed_out = false;
  bool diverged = false;
  int length = 0;  // policy steps
  double return_sum = 0;
};

// What the last Step() produced, one entry per env.
struct StepResult {
  Eigen::VectorXf reward;        // E
  std::vector<uint8_t> failure;  // root height deviation (or optional checks)
  std::vector<uint8_t> timeout;  // reference end: bootstrapped, not a failure
  std::vector<uint8_t>
      diverged;           // simulation diverged (MuJoCo's bad qpos/qvel/qacc reset): truncation
  std::vector<int> bin;   // bin of the transition's state (frame t)
  std::vector<int> clip;  // clip (role's set) of the transition
  Eigen::MatrixXd terms;  // kNumRewardTerms x E, unweighted
  std::vector<EpisodeStats> finished;  // episodes that ended in this step
};

// Wall seconds of BatchedEnv::Step by part, summed since the env was made (steady clock).
struct StepTimes {
  double physics_s = 0;      // PD torques, mj_step substeps, pushes
  double task_s = 0;         // kinematics, rewards, terminations
  double observation_s = 0;  // proprioception, noise, history, the observation vectors
  double reset_s = 0;        // a finished env's new start and reset
  double total() const { return physics_s + task_s + observation_s + reset_s; }
};

class BatchedEnv {
 public:
  // `library` holds the motions; `acquisition_clips` / `consolidation_clips` are each role's
  // clip set (a role with envs needs a nonempty set). Errors: bad options, bad clip refs.
  static StatusOr<std::unique_ptr<BatchedEnv>> Create(
      const EnvOptions& options, std::shared_ptr<const motion::MotionLibrary> library,
      std::vector<motion::ClipRef> acquisition_clips,
      std::vector<motion::ClipRef> consolidation_clips);
  BatchedEnv(const BatchedEnv&) = delete;
  BatchedEnv& operator=(const BatchedEnv&) = delete;
  ~BatchedEnv();

  // Resets every env to a sampled start and writes the observations.
  void Reset();
  // Advances every env one policy step with `actions` (29 x E, raw policy outputs).
  void Step(const Eigen::Ref<const Eigen::MatrixXf>& actions);

  int num_envs() const { return static_cast<int>(slots_.size()); }
  const ObsLayout& layout() const { return layout_; }
  const Eigen::MatrixXf& actor_obs() const { return actor_obs_; }    // actor_dim x E
  const Eigen::MatrixXf& critic_obs() const { return critic_obs_; }  // critic_dim x E
  const StepResult& result() const { return result_; }
  Role role(int env) const;
  int64_t diverged_count() const { return diverged_count_; }
  const StepTimes& step_times() const { return step_times_; }
  // Scales the randomization ranges (ScaledRandomization): episodes that start from now on
  // draw their dynamics and start perturbation at this strength; pushes, observation noise
  // and token perturbation follow it at once. 1 is the config's full strength.
  void SetRandomizationStrength(double strength);
  double randomization_strength() const { return randomization_strength_; }

  // The acquisition sampler (adaptive) and its layout; an actor applies published tables
  // with SetProbabilities. The consolidation sampler is uniform.
  sim::BinSampler& acquisition_sampler() { return *acq_sampler_; }
  const sim::BinLayout& layout_of(Role role) const;

  // Test and deployment hooks.
  // Restarts env `env` at frame `frame` of clip `clip` of its role's set.
  void ResetEnvTo(int env, int clip, int frame);
  const mjModel* model(int env) const;
  mjData* data(int env);
  const EpisodeDynamics& dynamics(int env) const;
  int frame(int env) const;  // frame within the clip
  int clip(int env) const;
  const PdGains& gains() const { return gains_; }
  // Reference tracked-body state of `env`'s clip at `frame` (world frame).
  void ReferenceBodies(int env, int frame, BodyState* out) const;
  // The robot's tracked-body state of `env` now (needs kinematics up to date).
  void RobotBodies(int env, BodyState* out) const;

 private:
  struct Slot;
  BatchedEnv(const EnvOptions& options, std::shared_ptr<const motion::MotionLibrary> library,
             sim::ModelPtr nominal);

  void ResetSlot(int i, const sim::StartFrame& start);
  void SampleAndReset(int i);
  void StepSlot(int i, const float* action);
  void WriteObservations(int i, const BodyState& robot);
  int ClipFrames(const Slot& s) const;
  int MotionFrame(const Slot& s, int frame) const;
  const motion::MotionView& View(const Slot& s) const;
  void Contacts(const Slot& s, int* undesired, double* feet_slip, const BodyState& robot) const;
  bool Failed(const Slot& s, const BodyState& robot, const BodyState& ref) const;

  EnvOptions options_;
  ObsLayout layout_;
  std::shared_ptr<const motion::MotionLibrary> library_;
  std::vector<motion::MotionView> views_;
  sim::ModelPtr nominal_;
  PdGains gains_;
  Randomizer randomizer_;
  double randomization_strength_ = 1.0;
  std::vector<motion::ClipRef> clips_[2];
  std::unique_ptr<sim::BinSampler> acq_sampler_;
  std::unique_ptr<sim::UniformSampler> con_sampler_;
  std::array<int, sim::kNumTracked> body_ids_{};
  std::array<int, 2> foot_ids_{};
  std::vector<uint8_t> undesired_body_;  // per body id: counts as an undesired contact
  std::array<double, sim::kNumJoints> soft_lower_{}, soft_upper_{};
  double step_dt_s_ = 0.02;
  std::vector<std::unique_ptr<Slot>> slots_;
  Eigen::MatrixXf actor_obs_, critic_obs_;
  StepResult result_;
  int64_t diverged_count_ = 0;
  StepTimes step_times_;
};

}  // namespace rgmt::env

#endif  // RGMT_COMMON_ENV_ENV_H_
