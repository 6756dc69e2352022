#include "common/env/env.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "common/util/files.h"
#include "common/util/random.h"

namespace rgmt::env {
namespace {

using Clock = std::chrono::steady_clock;

double Elapsed(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

int RoleIndex(Role r) { return r == Role::kAcquisition ? 0 : 1; }

// MuJoCo's counters of the states it found unstable and silently reset (bad qpos, qvel or
// qacc: mj_checkPos / mj_checkVel / mj_checkAcc).
int InstabilityWarnings(const mjData* d) {
  return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number +
         d->warning[mjWARN_BADQACC].number;
}

}  // namespace

void ResetDynamicState(const mjModel* m, mjData* d) {
  d->time = 0;
  mju_zero(d->ctrl, m->nu);
  mju_zero(d->act, m->na);
  mju_zero(d->qfrc_applied, m->nv);
  mju_zero(d->xfrc_applied, 6 * m->nbody);
  mju_zero(d->qacc_warmstart, m->nv);
  mju_zero(d->qacc, m->nv);
  for (int w = 0; w < mjNWARNING; ++w) d->warning[w].number = d->warning[w].lastinfo = 0;
}

PdGains PdGains::FromConfig(const config::ControlConfig& control) {
  PdGains g;
  const double w = 2.0 * M_PI * control.pd_natural_freq_hz();
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double arm = sim::kArmature[j];
    g.kp[j] = arm * w * w;
    g.kd[j] = 2.0 * control.pd_damping_ratio() * arm * w;
    g.effort[j] = sim::kEffortLimit[j];
    g.action_scale[j] = control.action_scale() * g.effort[j] / g.kp[j];
  }
  return g;
}

Status EnvOptions::Validate() const {
  if (num_envs < 1)
    return InvalidArgumentError("num_envs (" + std::to_string(num_envs) + ") must be >= 1");
  if (num_consolidation < 0 || num_consolidation > num_envs) {
    return InvalidArgumentError("num_consolidation (" + std::to_string(num_consolidation) +
                                ") must be in [0, num_envs (" + std::to_string(num_envs) + ")]");
  }
  return OkStatus();
}

struct BatchedEnv::Slot {
  sim::ModelPtr m;
  sim::DataPtr d;
  std::mt19937_64 rng;
  Role role = Role::kAcquisition;
  int clip = 0;
  int frame = 0;
  int start_bin = 0;
  EpisodeDynamics dyn;
  double time_s = 0;
  double next_push_s = 0;
  ObservationHistory hist;
  std::array<double, sim::kNumJoints> prev_action{};
  int length = 0;
  double return_sum = 0;
  int badqacc = 0;
  explicit Slot(int history) : hist(history) {}
};

BatchedEnv::BatchedEnv(const EnvOptions& options,
                       std::shared_ptr<const motion::MotionLibrary> library, sim::ModelPtr nominal)
    : options_(options),
      library_(std::move(library)),
      nominal_(std::move(nominal)),
      gains_(PdGains::FromConfig(options.env.control())),
      randomizer_(options.env.randomization(), nominal_.get()) {}

BatchedEnv::~BatchedEnv() = default;

StatusOr<std::unique_ptr<BatchedEnv>> BatchedEnv::Create(
    const EnvOptions& options, std::shared_ptr<const motion::MotionLibrary> library,
    std::vector<motion::ClipRef> acquisition_clips,
    std::vector<motion::ClipRef> consolidation_clips) {
  RGMT_RETURN_IF_ERROR(options.Validate());
  if (library == nullptr) return InvalidArgumentError("no motion library");
  const int num_acq = options.num_envs - options.num_consolidation;
  if (num_acq > 0 && acquisition_clips.empty())
    return InvalidArgumentError("acquisition envs need a nonempty clip set");
  if (options.num_consolidation > 0 && consolidation_clips.empty()) {
    return InvalidArgumentError("consolidation envs need a nonempty clip set");
  }
  const double fps =
      1.0 / (options.env.control().physics_dt_s() * options.env.control().decimation());
  for (const auto* set : {&acquisition_clips, &consolidation_clips}) {
    for (const motion::ClipRef& c : *set) {
      if (c.motion < 0 || c.motion >= library->motions_size()) {
        return InvalidArgumentError("clip refers to motion " + std::to_string(c.motion) +
                                    " of a library of " + std::to_string(library->motions_size()));
      }
      const motion::Motion& m = library->motions(c.motion);
      if (c.start_frame < 0 || c.num_frames < 2 || c.start_frame + c.num_frames > m.num_frames()) {
        return InvalidArgumentError("motion '" + m.name() + "': clip [" +
                                    std::to_string(c.start_frame) + ", +" +
                                    std::to_string(c.num_frames) + ") is not inside its " +
                                    std::to_string(m.num_frames()) + " frames (clips need >= 2)");
      }
      if (std::fabs(m.fps() - fps) > 1e-6) {
        char msg[160];
        std::snprintf(msg, sizeof(msg),
                      "' is at %g fps; the policy runs at %g Hz (import it at that rate)", m.fps(),
                      fps);
        return InvalidArgumentError("motion '" + m.name() + msg);
      }
    }
  }
  RGMT_ASSIGN_OR_RETURN(sim::ModelPtr nominal, sim::LoadModel(AssetPath(options.env.model_file())));
  RGMT_RETURN_IF_ERROR(sim::ValidateG1Layout(nominal.get()));
  nominal->opt.timestep = options.env.control().physics_dt_s();
  std::unique_ptr<BatchedEnv> env(new BatchedEnv(options, std::move(library), std::move(nominal)));
  env->clips_[0] = std::move(acquisition_clips);
  env->clips_[1] = std::move(consolidation_clips);
  env->layout_.history = options.env.observation().history_length();
  env->layout_.half_window = options.env.observation().ref_half_window();
  env->step_dt_s_ = 1.0 / fps;
  for (const motion::Motion& m : env->library_->motions()) env->views_.emplace_back(m);

  auto layout_of = [&](const std::vector<motion::ClipRef>& clips) {
    std::vector<int> frames;
    for (const motion::ClipRef& c : clips) frames.push_back(c.num_frames);
    return sim::BinLayout(frames, fps, options.sampling.bin_duration_s());
  };
  if (!env->clips_[0].empty()) {
    env->acq_sampler_ = std::make_unique<sim::BinSampler>(
        layout_of(env->clips_[0]), sim::SamplingOptions::FromConfig(options.sampling));
  }
  if (!env->clips_[1].empty())
    env->con_sampler_ = std::make_unique<sim::UniformSampler>(layout_of(env->clips_[1]));

  const mjModel* m = env->nominal_.get();
  env->body_ids_ = sim::TrackedBodyIds(m);
  for (int f = 0; f < 2; ++f) env->foot_ids_[f] = mj_name2id(m, mjOBJ_BODY, sim::kFootBodies[f]);
  env->undesired_body_.assign(m->nbody, 1);
  env->undesired_body_[0] = 0;  // world
  for (const char* name : {"left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link",
                           "right_wrist_yaw_link"}) {
    const int id = mj_name2id(m, mjOBJ_BODY, name);
    if (id >= 0) env->undesired_body_[id] = 0;
  }
  const double frac = options.env.reward().soft_joint_limit_fraction();
  for (int j = 0; j < sim::kNumJoints; ++j) {
    const double lo = m->jnt_range[2 * (j + 1)], hi = m->jnt_range[2 * (j + 1) + 1];
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo) * frac;
    env->soft_lower_[j] = mid - half;
    env->soft_upper_[j] = mid + half;
  }

  const int E = options.num_envs;
  for (int i = 0; i < E; ++i) {
    auto slot = std::make_unique<Slot>(env->layout_.history);
    slot->m.reset(mj_copyModel(nullptr, m));
    slot->d = sim::MakeData(slot->m.get());
    slot->role = i >= E - options.num_consolidation ? Role::kConsolidation : Role::kAcquisition;
    slot->rng.seed(SplitMix64(options.seed * 0x632be59bd9b4e019ULL +
                              static_cast<uint64_t>(options.first_env_index + i)));
    env->slots_.push_back(std::move(slot));
  }
  env->actor_obs_.setZero(env->layout_.actor_dim(), E);
  env->critic_obs_.setZero(env->layout_.critic_dim(), E);
  StepResult& r = env->result_;
  r.reward.setZero(E);
  r.failure.assign(E, 0);
  r.timeout.assign(E, 0);
  r.diverged.assign(E, 0);
  r.bin.assign(E, 0);
  r.clip.assign(E, 0);
  r.terms.setZero(kNumRewardTerms, E);
  r.finished.reserve(E);
  env->SetRandomizationStrength(options.randomization_strength);
  env->Reset();
  return env;
}

Role BatchedEnv::role(int env) const { return slots_[env]->role; }
const mjModel* BatchedEnv::model(int env) const { return slots_[env]->m.get(); }
mjData* BatchedEnv::data(int env) { return slots_[env]->d.get(); }
const EpisodeDynamics& BatchedEnv::dynamics(int env) const { return slots_[env]->dyn; }
int BatchedEnv::frame(int env) const { return slots_[env]->frame; }
int BatchedEnv::clip(int env) const { return slots_[env]->clip; }

const sim::BinLayout& BatchedEnv::layout_of(Role role) const {
  if (role == Role::kAcquisition) {
    RGMT_CHECK(acq_sampler_ != nullptr) << "no acquisition clips";
    return acq_sampler_->layout();
  }
  RGMT_CHECK(con_sampler_ != nullptr) << "no consolidation clips";
  return con_sampler_->layout();
}

int BatchedEnv::ClipFrames(const Slot& s) const {
  return clips_[RoleIndex(s.role)][s.clip].num_frames;
}

int BatchedEnv::MotionFrame(const Slot& s, int frame) const {
  const motion::ClipRef& c = clips_[RoleIndex(s.role)][s.clip];
  return c.start_frame + std::clamp(frame, 0, c.num_frames - 1);
}

const motion::MotionView& BatchedEnv::View(const Slot& s) const {
  return views_[clips_[RoleIndex(s.role)][s.clip].motion];
}

void BatchedEnv::SetRandomizationStrength(double strength) {
  if (strength == randomization_strength_) return;
  randomization_strength_ = strength;
  randomizer_ =
      Randomizer(ScaledRandomization(options_.env.randomization(), strength), nominal_.get());
}

void BatchedEnv::Reset() {
  for (int i = 0; i < num_envs(); ++i) SampleAndReset(i);
}

void BatchedEnv::SampleAndReset(int i) {
  Slot& s = *slots_[i];
  const sim::StartFrame start =
      s.role == Role::kAcquisition ? acq_sampler_->Sample(s.rng) : con_sampler_->Sample(s.rng);
  ResetSlot(i, start);
}

void BatchedEnv::ResetEnvTo(int env, int clip, int frame) {
  Slot& s = *slots_[env];
  const auto& clips = clips_[RoleIndex(s.role)];
  RGMT_CHECK(clip >= 0 && clip < static_cast<int>(clips.size())) << "clip " << clip;
  RGMT_CHECK(frame >= 0 && frame < clips[clip].num_frames - 1) << "frame " << frame;
  ResetSlot(env, {clip, frame, layout_of(s.role).BinOf(clip, frame)});
}

void BatchedEnv::ResetSlot(int i, const sim::StartFrame& start) {
  Slot& s = *slots_[i];
  s.clip = start.clip;
  s.frame = start.frame;
  s.start_bin = start.bin;
  const bool randomize = s.role == Role::kAcquisition || options_.randomize_consolidation;
  randomizer_.SampleEpisode(s.rng, randomize, s.m.get(), &s.dyn);
  s.time_s = 0;
  s.next_push_s = randomizer_.NextPushInterval(s.rng, randomize);
  mjData* d = s.d.get();
  ResetDynamicState(s.m.get(), d);
  const motion::MotionView& view = View(s);
  view.Qpos(MotionFrame(s, s.frame), d->qpos);
  view.Qvel(MotionFrame(s, s.frame), d->qvel);
  if (randomize && randomizer_.reset_state_perturbation()) {
    randomizer_.PerturbStartState(s.rng, soft_lower_.data(), soft_upper_.data(), d->qpos, d->qvel);
  }
  mj_forward(s.m.get(), d);
  s.badqacc = InstabilityWarnings(d);
  s.prev_action.fill(0);
  s.length = 0;
  s.return_sum = 0;
  float prop[kPropDim];
  ComputeProp(d, s.dyn.zero_offset.data(), prop);
  if (randomize && randomizer_.observation_noise()) randomizer_.AddObservationNoise(s.rng, prop);
  s.hist.Reset(prop);
  BodyState robot;
  RobotBodies(i, &robot);
  WriteObservations(i, robot);
}

void BatchedEnv::ReferenceBodies(int env, int frame, BodyState* out) const {
  const Slot& s = *slots_[env];
  const motion::MotionView& view = View(s);
  const int f = MotionFrame(s, frame);
  for (int b = 0; b < sim::kNumTracked; ++b) {
    const float* p = view.body_pos(f, b);
    const float* q = view.body_quat(f, b);
    const float* v = view.body_lin_vel(f, b);
    const float* w = view.body_ang_vel(f, b);
    for (int k = 0; k < 3; ++k) {
      out->pos[b][k] = p[k];
      out->lin_vel[b][k] = v[k];
      out->ang_vel[b][k] = w[k];
    }
    for (int k = 0; k < 4; ++k) out->quat[b][k] = q[k];
  }
}

void BatchedEnv::RobotBodies(int env, BodyState* out) const {
  const Slot& s = *slots_[env];
  const mjModel* m = s.m.get();
  const mjData* d = s.d.get();
  for (int b = 0; b < sim::kNumTracked; ++b) {
    const int id = body_ids_[b];
    double vel[6];
    // At the body origin (xpos), as the reference's finite differences of body origins;
    // mjOBJ_BODY would give the velocity at the body's centre of mass.
    mj_objectVelocity(m, d, mjOBJ_XBODY, id, vel, 0);  // [angular, linear], world frame
    for (int k = 0; k < 3; ++k) {
      out->pos[b][k] = d->xpos[3 * id + k];
      out->ang_vel[b][k] = vel[k];
      out->lin_vel[b][k] = vel[3 + k];
    }
    for (int k = 0; k < 4; ++k) out->quat[b][k] = d->xquat[4 * id + k];
  }
}

void BatchedEnv::Contacts(const Slot& s, int* undesired, double* feet_slip,
                          const BodyState& robot) const {
  const mjModel* m = s.m.get();
  const mjData* d = s.d.get();
  const double threshold = options_.env.reward().undesired_contact_force_n();
  uint64_t touched[4] = {0, 0, 0, 0};  // bitset over body ids (< 256)
  bool foot_contact[2] = {false, false};
  for (int c = 0; c < d->ncon; ++c) {
    double f[6];
    mj_contactForce(m, d, c, f);
    if (f[0] <= threshold) continue;
    for (int g : {d->contact[c].geom1, d->contact[c].geom2}) {
      const int b = m->geom_bodyid[g];
      if (b < 256) touched[b / 64] |= 1ULL << (b % 64);
      if (b == foot_ids_[0]) foot_contact[0] = true;
      if (b == foot_ids_[1]) foot_contact[1] = true;
    }
  }
  int count = 0;
  for (int b = 1; b < m->nbody && b < 256; ++b) {
    if (undesired_body_[b] && (touched[b / 64] >> (b % 64) & 1ULL)) ++count;
  }
  *undesired = count;
  double slip = 0;
  for (int f = 0; f < 2; ++f) {
    if (!foot_contact[f]) continue;
    for (int b = 0; b < sim::kNumTracked; ++b) {
      if (body_ids_[b] == foot_ids_[f])
        slip += std::hypot(robot.lin_vel[b][0], robot.lin_vel[b][1]);
    }
  }
  *feet_slip = slip;
}

bool BatchedEnv::Failed(const Slot& s, const BodyState& robot, const BodyState& ref) const {
  const config::TerminationConfig& t = options_.env.termination();
  const double ref_root_z = View(s).root_pos(MotionFrame(s, s.frame))[2];
  if (std::fabs(s.d->qpos[2] - ref_root_z) > t.root_height_threshold_m()) return true;
  if (t.anchor_orientation_check()) {
    const int a = AnchorIndex();
    const double down[3] = {0, 0, -1};
    double g_robot[3], g_ref[3];
    RotateIntoFrame(robot.quat[a].data(), down, g_robot);
    RotateIntoFrame(ref.quat[a].data(), down, g_ref);
    if (std::fabs(g_robot[2] - g_ref[2]) > t.anchor_gravity_threshold()) return true;
  }
  if (t.end_effector_check()) {
    for (const char* name : {"left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link",
                             "right_wrist_yaw_link"}) {
      for (int b = 0; b < sim::kNumTracked; ++b) {
        if (std::strcmp(sim::kTrackedBodies[b], name) == 0 &&
            std::fabs(robot.pos[b][2] - ref.pos[b][2]) > t.end_effector_height_threshold_m()) {
          return true;
        }
      }
    }
  }
  return false;
}

void BatchedEnv::Step(const Eigen::Ref<const Eigen::MatrixXf>& actions) {
  RGMT_CHECK(actions.rows() == kActionDim && actions.cols() == num_envs())
      << "actions " << actions.rows() << " x " << actions.cols() << ", expected " << kActionDim
      << " x " << num_envs();
  result_.finished.clear();
  for (int i = 0; i < num_envs(); ++i) StepSlot(i, actions.col(i).data());
}

void BatchedEnv::StepSlot(int i, const float* action_f) {
  Slot& s = *slots_[i];
  mjModel* m = s.m.get();
  mjData* d = s.d.get();
  const config::ControlConfig& control = options_.env.control();
  const double clip_a = control.action_clip();
  std::array<double, sim::kNumJoints> action{};
  for (int j = 0; j < sim::kNumJoints; ++j) {
    action[j] = clip_a > 0 ? std::clamp<double>(action_f[j], -clip_a, clip_a) : action_f[j];
  }
  result_.bin[i] = layout_of(s.role).BinOf(s.clip, s.frame);
  result_.clip[i] = s.clip;

  // q_tar = q_ref(t) + s * a, held for `decimation` substeps of our PD.
  const float* q_ref = View(s).joint_pos(MotionFrame(s, s.frame));
  std::array<double, sim::kNumJoints> q_tar, kp, kd, limit;
  for (int j = 0; j < sim::kNumJoints; ++j) {
    q_tar[j] = q_ref[j] + gains_.action_scale[j] * action[j];
    kp[j] = gains_.kp[j] * s.dyn.kp_scale[j];
    kd[j] = gains_.kd[j] * s.dyn.kd_scale[j];
    limit[j] = gains_.effort[j] * s.dyn.motor_strength[j];
  }
  const auto& strength = s.dyn.motor_strength;
  const Clock::time_point t_physics = Clock::now();
  for (int k = 0; k < control.decimation(); ++k) {
    for (int j = 0; j < sim::kNumJoints; ++j) {
      const double q_meas = d->qpos[7 + j] + s.dyn.zero_offset[j];
      const double tau = strength[j] * (kp[j] * (q_tar[j] - q_meas) - kd[j] * d->qvel[6 + j]);
      d->ctrl[j] = std::clamp(tau, -limit[j], limit[j]);
    }
    mj_step(m, d);
    s.time_s += m->opt.timestep;
    if (s.time_s >= s.next_push_s) {
      randomizer_.ApplyPush(s.rng, d);
      s.next_push_s += randomizer_.NextPushInterval(s.rng, true);
    }
  }
  bool diverged = InstabilityWarnings(d) > s.badqacc;
  for (int k = 0; k < m->nq && !diverged; ++k) diverged = !std::isfinite(d->qpos[k]);
  const Clock::time_point t_task = Clock::now();
  step_times_.physics_s += Elapsed(t_physics, t_task);
  // Positions, orientations and velocities of the new state.
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_comVel(m, d);
  s.frame += 1;

  BodyState robot, ref;
  RobotBodies(i, &robot);
  ReferenceBodies(i, s.frame, &ref);
  int undesired = 0;
  double slip = 0;
  Contacts(s, &undesired, &slip, robot);
  std::array<double, sim::kNumJoints> q;
  for (int j = 0; j < sim::kNumJoints; ++j) q[j] = d->qpos[7 + j];
  RewardInputs in;
  in.robot = &robot;
  in.ref = &ref;
  in.action = action.data();
  in.prev_action = s.prev_action.data();
  in.joint_pos = q.data();
  in.soft_lower = soft_lower_.data();
  in.soft_upper = soft_upper_.data();
  in.undesired_contacts = undesired;
  in.feet_slip = slip;
  double* terms = result_.terms.col(i).data();
  ComputeRewardTerms(in, options_.env.reward(), terms);
  const double reward = diverged ? 0.0 : WeightedReward(terms, options_.env.reward(), step_dt_s_);
  result_.reward[i] = static_cast<float>(reward);
  s.return_sum += reward;
  s.length += 1;
  s.prev_action = action;

  const bool failed = !diverged && Failed(s, robot, ref);
  const bool timeout = !diverged && !failed && s.frame >= ClipFrames(s) - 1;
  result_.failure[i] = failed;
  result_.timeout[i] = timeout;
  result_.diverged[i] = diverged;
  if (failed || timeout || diverged) {
    if (diverged) ++diverged_count_;
    EpisodeStats e;
    e.env = i;
    e.role = s.role;
    e.clip = s.clip;
    e.start_bin = s.start_bin;
    e.end_bin = result_.bin[i];
    e.failed = failed;
    e.timed_out = timeout;
    e.diverged = diverged;
    e.length = s.length;
    e.return_sum = s.return_sum;
    result_.finished.push_back(e);
    const Clock::time_point t_reset = Clock::now();
    step_times_.task_s += Elapsed(t_task, t_reset);
    SampleAndReset(i);
    step_times_.reset_s += Elapsed(t_reset, Clock::now());
    return;
  }
  const Clock::time_point t_obs = Clock::now();
  step_times_.task_s += Elapsed(t_task, t_obs);
  float prop[kPropDim];
  ComputeProp(d, s.dyn.zero_offset.data(), prop);
  const bool randomize = s.role == Role::kAcquisition || options_.randomize_consolidation;
  if (randomize && randomizer_.observation_noise()) randomizer_.AddObservationNoise(s.rng, prop);
  float prev[kActionDim];
  for (int j = 0; j < kActionDim; ++j) prev[j] = action_f[j];
  s.hist.Push(prop, prev);
  WriteObservations(i, robot);
  step_times_.observation_s += Elapsed(t_obs, Clock::now());
}

void BatchedEnv::WriteObservations(int i, const BodyState& robot) {
  Slot& s = *slots_[i];
  const mjData* d = s.d.get();
  float* actor = actor_obs_.col(i).data();
  float* critic = critic_obs_.col(i).data();
  const bool randomize = s.role == Role::kAcquisition || options_.randomize_consolidation;
  s.hist.Write(actor + layout_.prop_history_offset());

  // Reference window, clean for the critic, perturbed for the actor.
  const motion::MotionView& view = View(s);
  const int L = layout_.half_window;
  for (int k = -L; k <= L; ++k) {
    const int f = MotionFrame(s, s.frame + k);
    double quat[4], v[3], w[3], jp[sim::kNumJoints];
    const float* rq = view.root_quat(f);
    const float* rv = view.root_lin_vel(f);
    const float* rw = view.root_ang_vel(f);
    const float* rj = view.joint_pos(f);
    for (int c = 0; c < 4; ++c) quat[c] = rq[c];
    for (int c = 0; c < 3; ++c) {
      v[c] = rv[c];
      w[c] = rw[c];
    }
    for (int j = 0; j < sim::kNumJoints; ++j) jp[j] = rj[j];
    float* clean = critic + layout_.critic_ref() + (k + L) * kTokenDim;
    ComputeRefToken(quat, v, w, jp, clean);
    float* token = actor + layout_.ref_offset() + (k + L) * kTokenDim;
    std::memcpy(token, clean, kTokenDim * sizeof(float));
    if (randomize && randomizer_.per_step_token_perturbation())
      randomizer_.PerturbToken(s.rng, token);
  }

  // Critic: noise-free o_t and a_{t-1}, then the privileged state.
  ComputeProp(d, nullptr, critic + layout_.critic_prop());
  for (int j = 0; j < kActionDim; ++j)
    critic[layout_.critic_action() + j] = static_cast<float>(s.prev_action[j]);
  const int f = MotionFrame(s, s.frame);
  critic[layout_.critic_ref_height()] = view.root_pos(f)[2];
  const int a = AnchorIndex();
  const double* anchor_pos = robot.pos[a].data();
  const double* anchor_quat = robot.quat[a].data();
  double inv_anchor[4];
  mju_negQuat(inv_anchor, anchor_quat);
  auto rel_pos = [&](const float* p, float* out) {
    double dp[3] = {p[0] - anchor_pos[0], p[1] - anchor_pos[1], p[2] - anchor_pos[2]}, r[3];
    mju_rotVecQuat(r, dp, inv_anchor);
    for (int k = 0; k < 3; ++k) out[k] = static_cast<float>(r[k]);
  };
  auto rel_quat = [&](const double* q, float* out) {
    double rq[4];
    mju_mulQuat(rq, inv_anchor, q);
    QuatToSixD(rq, out);
  };
  rel_pos(view.body_pos(f, a), critic + layout_.critic_ref_anchor_pos());
  double ref_anchor_q[4];
  for (int k = 0; k < 4; ++k) ref_anchor_q[k] = view.body_quat(f, a)[k];
  rel_quat(ref_anchor_q, critic + layout_.critic_ref_anchor_ori());
  for (int b = 0; b < sim::kNumTracked; ++b) {
    const float p[3] = {static_cast<float>(robot.pos[b][0]), static_cast<float>(robot.pos[b][1]),
                        static_cast<float>(robot.pos[b][2])};
    rel_pos(p, critic + layout_.critic_body_pos() + 3 * b);
    rel_quat(robot.quat[b].data(), critic + layout_.critic_body_ori() + 6 * b);
  }
  double v_base[3];
  RotateIntoFrame(d->qpos + 3, d->qvel, v_base);
  for (int k = 0; k < 3; ++k)
    critic[layout_.critic_base_lin_vel() + k] = static_cast<float>(v_base[k]);
}

}  // namespace rgmt::env
