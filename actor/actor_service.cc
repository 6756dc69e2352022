#include "actor/actor_service.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>

#include "common/config/variant.h"
#include "common/env/reward.h"
#include "common/motion/library.h"
#include "common/protocol/protocol.h"
#include "common/util/log.h"

namespace rgmt::actor {

using protocol::Inbox;
using Seconds = bus::Duration;

namespace {

// Where an actor's wall time goes since its first chunk, as one log line (the pipeline
// benchmark reads it): the env's parts, the policy, the trajectory copies, packing the
// message, publishing it, and waiting for weights and tables.
struct ActorTimes {
  double start = protocol::SteadySeconds();
  double next_log = start + 60;
  double pack_s = 0, bus_s = 0, wait_s = 0;

  std::string Line(const std::string& me, const RolloutWorker& w) const {
    const env::StepTimes& e = w.env().step_times();
    const double wall = std::max(1e-9, protocol::SteadySeconds() - start);
    auto pct = [&](double v) {
      char buf[16];
      std::snprintf(buf, sizeof(buf), "%.1f", 100 * v / wall);
      return std::string(buf);
    };
    return me + ": time split over " + std::to_string(static_cast<int>(wall)) + " s: physics " +
           pct(e.physics_s) + "%, task " + pct(e.task_s) + "%, observation " +
           pct(e.observation_s) + "%, reset " + pct(e.reset_s) + "%, inference " +
           pct(w.inference_s()) + "%, record " + pct(w.record_s()) + "%, pack " + pct(pack_s) +
           "%, bus " + pct(bus_s) + "%, waiting " + pct(wait_s) + "%";
  }
};

}  // namespace

void PackTrajectory(const Trajectory& t, int actor_id, int env_offset, int64_t sampling_version,
                    wire::TrajectoryChunk* c) {
  c->set_actor_id(actor_id);
  c->set_env_offset(env_offset);
  c->set_policy_version(t.policy_version);
  c->set_sampling_version(sampling_version);
  c->set_num_envs(t.num_envs);
  c->set_horizon(t.horizon);
  c->set_obs_dim(static_cast<int>(t.actor_obs.rows()));
  c->set_critic_dim(static_cast<int>(t.critic_obs.rows()));
  c->set_action_dim(static_cast<int>(t.actions.rows()));
  protocol::PackArray(t.actor_obs.data(), t.actor_obs.size(), c->mutable_actor_obs());
  protocol::PackArray(t.critic_obs.data(), t.critic_obs.size(), c->mutable_critic_obs());
  protocol::PackArray(t.actions.data(), t.actions.size(), c->mutable_actions());
  protocol::PackArray(t.mean.data(), t.mean.size(), c->mutable_mean());
  protocol::PackArray(t.std.data(), t.std.size(), c->mutable_std());
  protocol::PackArray(t.log_prob.data(), t.log_prob.size(), c->mutable_log_prob());
  protocol::PackArray(t.reward.data(), t.reward.size(), c->mutable_reward());
  protocol::PackArray(t.failure.data(), t.failure.size(), c->mutable_failure());
  protocol::PackArray(t.timeout.data(), t.timeout.size(), c->mutable_timeout());
  protocol::PackArray(t.diverged.data(), t.diverged.size(), c->mutable_diverged());
  protocol::PackArray(t.role.data(), t.role.size(), c->mutable_role());
  protocol::PackArray(t.clip.data(), t.clip.size(), c->mutable_clip());
  protocol::PackArray(t.bin.data(), t.bin.size(), c->mutable_bin());
  protocol::PackArray(t.last_critic_obs.data(), t.last_critic_obs.size(),
                      c->mutable_last_critic_obs());
  c->clear_term_sum();
  c->clear_term_names();
  for (const env::RewardTermSpec& term : env::RewardTerms()) {
    c->add_term_sum(t.term_sum[term.term]);
    c->add_term_names(term.name);
  }
  c->set_term_count(t.term_count);
  c->clear_episodes();
  for (const env::EpisodeStats& e : t.episodes) {
    wire::EpisodeSummary* s = c->add_episodes();
    s->set_role(static_cast<int>(e.role));
    s->set_clip(e.clip);
    s->set_start_bin(e.start_bin);
    s->set_end_bin(e.end_bin);
    s->set_failed(e.failed);
    s->set_timed_out(e.timed_out);
    s->set_length(e.length);
    s->set_return_sum(e.return_sum);
  }
}

struct ActorService::Impl {
  ActorOptions options;
  bus::Bus* bus = nullptr;
  std::unique_ptr<protocol::HeaderStamper> stamper;
  std::shared_ptr<const motion::MotionLibrary> library;
  std::vector<motion::ClipRef> all_clips;
  uint32_t library_crc = 0;
  config::EnvSplit split;
  nn::PolicyIo io;
  std::unique_ptr<nn::Policy> prototype;

  std::unique_ptr<Inbox<wire::PolicyWeights>> weights_in;
  std::unique_ptr<Inbox<wire::SamplingTable>> table_in;
  std::unique_ptr<Inbox<wire::RunControl>> control_in;
  std::unique_ptr<bus::TypedPublisher<wire::TrajectoryChunk>> chunk_out;
  std::unique_ptr<bus::TypedPublisher<wire::EpisodeReport>> report_out;
  std::unique_ptr<bus::TypedPublisher<wire::Heartbeat>> heartbeat_out;

  // Shared with the heartbeat thread.
  std::atomic<int> state{wire::Heartbeat::STARTING};
  std::atomic<int64_t> version{-1};
  std::atomic<int64_t> chunks{0};
  std::atomic<int64_t> steps{0};  // env steps, counted by the rollout worker
  std::atomic<double> steps_per_s{0};
  std::unique_ptr<protocol::FreezeWatch> freeze;  // ticked by the heartbeat thread
  std::mutex mu;
  std::condition_variable cv;
  bool heartbeat_done = false;
  ActorCounters counters;  // guarded by mu

  bool stop_requested = false;  // RunControl STOP seen

  bool Stopped() {
    if (options.stop != nullptr && options.stop->load()) return true;
    wire::RunControl c;
    (void)protocol::TakeControl(*control_in, &c, &stop_requested);
    return stop_requested;
  }

  int64_t Refused() const {
    return static_cast<int64_t>(weights_in->refusals().total() + table_in->refusals().total() +
                                control_in->refusals().total());
  }

  void HeartbeatLoop() {
    const double period = options.config.runtime().timing().heartbeat_period_s();
    // One heartbeat per period, and a last one when Run ends (state STOPPING, final counts),
    // so that a short run still reports what it refused and that it stopped cleanly.
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      const bool last = heartbeat_done;
      lock.unlock();
      freeze->Tick(protocol::SteadySeconds());
      wire::Heartbeat h;
      stamper->Stamp(protocol::kHeartbeats, h.mutable_header());
      h.set_actor_id(options.actor_id);
      h.set_host(protocol::HostName());
      h.set_pid(static_cast<int>(getpid()));
      h.set_num_envs(split.acquisition + split.consolidation);
      h.set_num_acquisition(split.acquisition);
      h.set_num_consolidation(split.consolidation);
      h.set_policy_version(std::max<int64_t>(0, version.load()));
      h.set_state(static_cast<wire::Heartbeat::State>(state.load()));
      h.set_steps_per_s(steps_per_s.load());
      h.set_chunks(chunks.load());
      h.set_steps(steps.load(std::memory_order_relaxed));
      h.set_refused(Refused());
      const Status s = heartbeat_out->Publish(h, Seconds(0));
      if (!s.ok()) {
        RGMT_LOG(WARNING) << "actor " << options.actor_id << ": heartbeat: " << s.message();
      }
      lock.lock();
      if (last) break;
      cv.wait_for(lock, std::chrono::duration<double>(period), [&] { return heartbeat_done; });
    }
  }

  // Checks a table against the clip lists and bin count this actor was built with.
  Status MatchesBuilt(const wire::SamplingTable& t, const wire::SamplingTable& built,
                      int num_bins) const {
    if (!std::equal(t.acquisition_clips().begin(), t.acquisition_clips().end(),
                    built.acquisition_clips().begin(), built.acquisition_clips().end()) ||
        !std::equal(t.consolidation_clips().begin(), t.consolidation_clips().end(),
                    built.consolidation_clips().begin(), built.consolidation_clips().end())) {
      return InvalidArgumentError(
          "its clip sets differ from the ones this actor started with (restart the actor "
          "to follow a new stratification)");
    }
    if (split.acquisition > 0 && t.probabilities_size() != num_bins) {
      return InvalidArgumentError("it has " + std::to_string(t.probabilities_size()) +
                                  " probabilities, this actor's "
                                  "acquisition clips have " +
                                  std::to_string(num_bins) + " bins");
    }
    return OkStatus();
  }
};

ActorService::ActorService(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ActorService::~ActorService() = default;

StatusOr<std::unique_ptr<ActorService>> ActorService::Create(const ActorOptions& options,
                                                             bus::Bus* bus) {
  if (options.actor_id < 0)
    return InvalidArgumentError("actor id (" + std::to_string(options.actor_id) + ") must be >= 0");
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.options = options;
  m.bus = bus;
  const config::RunConfig& cfg = options.config;
  m.freeze = std::make_unique<protocol::FreezeWatch>(std::max(
      cfg.runtime().bus().lease_duration_s(), 2 * cfg.runtime().timing().heartbeat_period_s()));
  m.stamper = std::make_unique<protocol::HeaderStamper>(
      bus->run_id(), protocol::MakeSenderId("actor" + std::to_string(options.actor_id)));
  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib, motion::LoadConfiguredLibrary(cfg.motions()));
  m.library = std::make_shared<const motion::MotionLibrary>(std::move(lib));
  m.all_clips = motion::AllClips(*m.library);
  m.library_crc = protocol::LibraryCrc(m.all_clips);
  RGMT_ASSIGN_OR_RETURN(config::VariantSettings settings,
                        config::SettingsForVariant(cfg.variant(), cfg.pace()));
  m.split = config::SplitEnvs(cfg.runtime().envs_per_actor(), settings.acquisition_fraction);
  m.io.history_length = cfg.env().observation().history_length();
  m.io.ref_tokens = 2 * cfg.env().observation().ref_half_window() + 1;
  RGMT_ASSIGN_OR_RETURN(m.prototype, nn::Policy::Create(cfg.policy(), m.io, 0));
  const int num_params = static_cast<int>(m.prototype->num_params());
  const int num_clips = static_cast<int>(m.all_clips.size());
  const uint32_t crc = m.library_crc;
  RGMT_ASSIGN_OR_RETURN(
      m.weights_in, Inbox<wire::PolicyWeights>::Create(
                        *bus, protocol::kWeights, 1, [num_params](const wire::PolicyWeights& w) {
                          return protocol::CheckWeights(w, num_params);
                        }));
  RGMT_ASSIGN_OR_RETURN(
      m.table_in, Inbox<wire::SamplingTable>::Create(
                      *bus, protocol::kSampling, 4, [num_clips, crc](const wire::SamplingTable& t) {
                        return protocol::CheckSamplingTable(t, num_clips, crc);
                      }));
  RGMT_ASSIGN_OR_RETURN(m.control_in, Inbox<wire::RunControl>::Create(*bus, protocol::kControl,
                                                                      protocol::kControlQueue,
                                                                      protocol::CheckRunControl));
  RGMT_ASSIGN_OR_RETURN(m.chunk_out, protocol::MakePublisher(*bus, protocol::kTrajectories));
  RGMT_ASSIGN_OR_RETURN(m.report_out, protocol::MakePublisher(*bus, protocol::kEpisodes));
  RGMT_ASSIGN_OR_RETURN(m.heartbeat_out, protocol::MakePublisher(*bus, protocol::kHeartbeats));
  return std::unique_ptr<ActorService>(new ActorService(std::move(impl)));
}

ActorCounters ActorService::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  ActorCounters c = impl_->counters;
  c.refused = impl_->Refused();
  return c;
}

// ActorService::Run's steps; they share the Impl's state and the worker they build.
struct ActorService::Loop {
  explicit Loop(Impl& impl)
      : m(impl),
        cfg(impl.options.config),
        id(impl.options.actor_id),
        me("actor " + std::to_string(impl.options.actor_id)),
        learner_watch(impl.options.config.runtime().timing().peer_lost_s()) {}

  Impl& m;
  const config::RunConfig& cfg;
  const int id;
  const std::string me;
  wire::SamplingTable table, built;  // the installed table; the one the worker was built for
  wire::PolicyWeights weights;       // the installed weights
  std::unique_ptr<RolloutWorker> worker;
  int num_bins = 0;
  int64_t first_env_index = 0;
  Eigen::VectorXf params;
  int64_t ignored_tables = 0;
  Trajectory traj;
  wire::TrajectoryChunk chunk;
  wire::EpisodeReport report;
  double round_trip_s = 0;  // sync: chunk published -> next weights, the last time
  int64_t resent = 0;
  protocol::PeerWatch learner_watch;
  ActorTimes times;

  // 1. The first sampling table (clip sets) and weights; false (with OK) when stopped first.
  StatusOr<bool> WaitForFirstInputs() {
    bool have_table = false, have_weights = false;
    double last_note = protocol::SteadySeconds();
    const double wait_from = last_note;
    while (!(have_table && have_weights)) {
      if (m.Stopped()) return false;
      const double waited = protocol::SteadySeconds() - wait_from;
      if (m.options.rejoin && waited > cfg.runtime().timing().peer_lost_s()) {
        return AbortedError(
            me + ": restarted into the run, but no " + (have_table ? "" : "sampling table ") +
            (have_table || have_weights ? "" : "and no ") + (have_weights ? "" : "weights ") +
            "in " + std::to_string(static_cast<int>(waited)) +
            " s (runtime.timing.peer_lost_s): the run's learner and coordinator are "
            "gone; exiting");
      }
      if (waited > cfg.runtime().timing().peer_wait_s()) {
        return UnavailableError(me + ": no " +
                                (have_table ? "" : "sampling table from the coordinator ") +
                                (have_table || have_weights ? "" : "and no ") +
                                (have_weights ? "" : "weights from the learner ") + "in " +
                                std::to_string(static_cast<int>(waited)) +
                                " s (runtime.timing.peer_wait_s): discovery or authentication "
                                "never completed; exiting for "
                                "a fresh participant");
      }
      if (!have_table) have_table = m.table_in->Take(Seconds(0.02), &table);
      if (!have_weights) have_weights = m.weights_in->Take(Seconds(0.02), &weights);
      if (protocol::SteadySeconds() - last_note > 10) {
        last_note = protocol::SteadySeconds();
        RGMT_LOG(INFO) << me << ": waiting for "
                       << (have_table ? "" : "the coordinator's sampling table ")
                       << (have_table || have_weights ? "" : "and ")
                       << (have_weights ? "" : "the learner's weights")
                       << " (matched writers: sampling table " << m.table_in->NumMatched()
                       << ", weights " << m.weights_in->NumMatched()
                       << "; received: " << m.table_in->counters().received << ", "
                       << m.weights_in->counters().received << ")";
      }
    }
    // Queues hold a few messages (so a refused stranger cannot push a real one out): start
    // from the newest.
    m.table_in->TakeLatest(&table);
    m.weights_in->TakeLatest(&weights);
    return true;
  }

  // 2. The rollout worker for the first table's clip sets, with the first weights installed.
  Status BuildWorker() {
    built = table;
    std::vector<motion::ClipRef> acq, con;
    for (int32_t c : table.acquisition_clips()) acq.push_back(m.all_clips[c]);
    for (int32_t c : table.consolidation_clips()) con.push_back(m.all_clips[c]);
    if (m.split.acquisition > 0 && acq.empty()) {
      return FailedPreconditionError(me + ": the sampling table has no acquisition clips for its " +
                                     std::to_string(m.split.acquisition) + " acquisition envs");
    }
    if (m.split.consolidation > 0 && con.empty()) {
      return FailedPreconditionError(me +
                                     ": the sampling table has no consolidation clips for its " +
                                     std::to_string(m.split.consolidation) + " consolidation envs");
    }
    WorkerOptions wo;
    wo.env.env = cfg.env();
    wo.env.sampling = cfg.sampling();
    wo.env.num_envs = cfg.runtime().envs_per_actor();
    wo.env.num_consolidation = m.split.consolidation;
    wo.env.seed = cfg.seed() + 1000003ULL * static_cast<uint64_t>(weights.version());
    wo.env.first_env_index = static_cast<int64_t>(id) * wo.env.num_envs;
    wo.env.randomization_strength = env::RampStrength(cfg.env().randomization(), weights.version());
    wo.horizon = cfg.ppo().horizon();
    wo.steps_done = &m.steps;
    first_env_index = wo.env.first_env_index;
    nn::SetGemmBackend(nn::GemmBackendOf(cfg.runtime()));
    RGMT_ASSIGN_OR_RETURN(
        worker, RolloutWorker::Create(wo, m.library, std::move(acq), std::move(con), *m.prototype));
    num_bins =
        m.split.acquisition > 0 ? worker->env().acquisition_sampler().layout().num_bins() : 0;
    RGMT_RETURN_IF_ERROR(m.MatchesBuilt(table, built, num_bins));
    params.resize(m.prototype->num_params());
    InstallWeights(weights);
    InstallTable(table);
    RGMT_LOG(INFO) << me << ": " << m.split.acquisition << " acquisition + "
                   << m.split.consolidation << " consolidation envs, weights version "
                   << weights.version() << ", "
                   << (cfg.runtime().sync()
                           ? "sync"
                           : "async (max lag " + std::to_string(cfg.runtime().max_policy_lag()) +
                                 ")");
    return OkStatus();
  }

  void InstallWeights(const wire::PolicyWeights& w) {
    protocol::UnpackArray(w.params(), params.data(), static_cast<size_t>(params.size()));
    worker->SetWeights(params, w.version());
    m.version.store(w.version());
    std::lock_guard<std::mutex> lock(m.mu);
    ++m.counters.weights_installed;
  }

  // Returns false (and keeps the old one) for a table that does not fit this actor.
  bool InstallTable(const wire::SamplingTable& t) {
    const Status s = m.MatchesBuilt(t, built, num_bins);
    if (!s.ok()) {
      // Tables come several times a second: log the 1st, 10th, 100th, ...
      if (++ignored_tables == 1 || ignored_tables == 10 || ignored_tables % 100 == 0) {
        RGMT_LOG(WARNING) << me << ": ignoring a sampling table (" << ignored_tables
                          << " so far): " << s.message();
      }
      return false;
    }
    if (num_bins > 0) {
      worker->env().acquisition_sampler().SetProbabilities(std::span<const double>(
          t.probabilities().data(), static_cast<size_t>(t.probabilities_size())));
    }
    table = t;
    std::lock_guard<std::mutex> lock(m.mu);
    ++m.counters.tables_installed;
    return true;
  }

  // kUnavailable (exit 1: the launcher restarts this actor with --rejoin, as a new DDS
  // participant) once this process froze for longer than its DDS lease and `resends` resends
  // of its chunk on new writers brought no weights: the learner dropped this participant and
  // Fast DDS 2.9.1 has not matched it again (fastdds_workarounds.h). OK otherwise.
  Status RejoinAfterAFreeze(int64_t resends) const {
    constexpr int64_t kResendsBeforeRejoin = 2;
    const double froze_s = m.freeze->froze_s();
    if (froze_s <= 0 || resends < kResendsBeforeRejoin) return OkStatus();
    char silence[96];
    std::snprintf(silence, sizeof(silence), "%.1f s, longer than the DDS lease (%.1f s", froze_s,
                  cfg.runtime().bus().lease_duration_s());
    return UnavailableError(
        me + ": silent for " + silence + ", runtime.bus.lease_duration_s), and " +
        std::to_string(resends) +
        " resends of its chunk brought no weights: the learner no longer hears this "
        "participant; exiting to rejoin the run as a new one");
  }

  // Writers made anew: a reader that dropped this actor's writers (a pause or a cut longer
  // than the DDS lease) may never match or ack the old ones again.
  Status RenewWriters() {
    RGMT_ASSIGN_OR_RETURN(m.chunk_out, protocol::MakePublisher(*m.bus, protocol::kTrajectories));
    RGMT_ASSIGN_OR_RETURN(m.report_out, protocol::MakePublisher(*m.bus, protocol::kEpisodes));
    return OkStatus();
  }

  // Publishes the chunk, then the report. Back-pressure: a full learner queue makes Publish
  // wait; it is retried until there is room, on new writers after runtime.timing.sync_resend_s.
  // kCancelled when the actor is stopped meanwhile.
  Status Send() {
    auto publish = [&](auto* out, const auto& msg, const char* what) -> Status {
      double since = protocol::SteadySeconds();
      for (;;) {
        const Status s = (*out)->Publish(msg, Seconds(1.0));
        if (s.ok()) return OkStatus();
        if (s.code() != StatusCode::kDeadlineExceeded) {
          return InternalError(me + ": publishing " + what + ": " + s.message());
        }
        if (m.Stopped()) return CancelledError("stopped");
        if (protocol::SteadySeconds() - since > cfg.runtime().timing().sync_resend_s()) {
          RGMT_LOG(WARNING) << me << ": " << what << " not taken for "
                            << cfg.runtime().timing().sync_resend_s()
                            << " s; sending on new writers";
          RGMT_RETURN_IF_ERROR(RenewWriters());
          since = protocol::SteadySeconds();
        }
      }
    };
    RGMT_RETURN_IF_ERROR(publish(&m.chunk_out, chunk, "a chunk"));
    return publish(&m.report_out, report, "episodes");
  }

  Status LearnerGone() {
    const double now = protocol::SteadySeconds();
    if (!learner_watch.Lost(m.weights_in->NumMatched(), now)) return OkStatus();
    return AbortedError(me + ": the learner is gone: no writer of its weights on the bus for " +
                        std::to_string(static_cast<int>(learner_watch.since(now))) +
                        " s (runtime.timing.peer_lost_s); exiting");
  }

  // 3. One horizon collected, packed and sent; false (with OK) when stopped meanwhile.
  StatusOr<bool> CollectAndSend() {
    m.state.store(wire::Heartbeat::COLLECTING);
    const double t0 = protocol::SteadySeconds();
    worker->Collect(&traj);
    const double t_pack = protocol::SteadySeconds();
    m.steps_per_s.store(traj.num_envs * traj.horizon / std::max(1e-9, t_pack - t0));
    PackTrajectory(traj, id, static_cast<int>(first_env_index), table.through_version(), &chunk);
    m.stamper->Stamp(protocol::kTrajectories, chunk.mutable_header());
    report.set_actor_id(id);
    report.set_policy_version(traj.policy_version);
    *report.mutable_episodes() = chunk.episodes();
    m.stamper->Stamp(protocol::kEpisodes, report.mutable_header());

    m.state.store(wire::Heartbeat::WAITING);
    const double t_send = protocol::SteadySeconds();
    times.pack_s += t_send - t_pack;
    if (Status s = Send(); !s.ok())
      return s.code() == StatusCode::kCancelled ? StatusOr<bool>(false) : s;
    times.bus_s += protocol::SteadySeconds() - t_send;
    m.chunks.fetch_add(1);
    std::lock_guard<std::mutex> lock(m.mu);
    ++m.counters.chunks;
    m.counters.last_version = traj.policy_version;
    return true;
  }

  // 4 (sync). New weights are the learner's receipt for the chunk. A chunk (or report) can be
  // lost without an error: a peer that was paused or cut off longer than its DDS lease drops
  // this writer, and data sent before it rediscovers it goes nowhere; sync PPO would then
  // wait forever. So without new weights after runtime.timing.sync_resend_s (or 4 round trips, if
  // longer), the chunk and the report are sent again; receivers keep one per actor and
  // version. Then the table with the episodes of the version before. false when stopped.
  StatusOr<bool> NextInputsSync() {
    const int64_t used = weights.version();
    std::string used_sender = weights.header().sender();
    wire::PolicyWeights next;
    bool got = false;
    const double sent_at = protocol::SteadySeconds();
    const int64_t resent_before = resent;
    double resend_at = sent_at + std::max(cfg.runtime().timing().sync_resend_s(), 4 * round_trip_s);
    while (!got) {
      if (m.Stopped()) return false;
      RGMT_RETURN_IF_ERROR(LearnerGone());
      if (m.weights_in->Take(Seconds(0.05), &next)) {
        if (next.version() == used && next.header().sender() != used_sender) {
          // A learner restarted at this chunk's version (resumed from the checkpoint of
          // it): the same weights, so the chunk stands. Sent to the new learner instead of
          // collecting another, which would move the envs on and the run off the course an
          // uninterrupted run takes (tests/deploy/cluster/resume_identity_test.sh).
          used_sender = next.header().sender();
          weights = next;
          RGMT_LOG(INFO) << me << ": a restarted learner at version " << used
                         << "; sending it the chunk of that version";
          if (Status s = Send(); !s.ok())
            return s.code() == StatusCode::kCancelled ? StatusOr<bool>(false) : s;
          continue;
        }
        got = next.version() != used || next.header().sender() != used_sender;
      }
      if (!got && protocol::SteadySeconds() > resend_at) {
        RGMT_RETURN_IF_ERROR(RejoinAfterAFreeze(resent - resent_before));
        ++resent;
        RGMT_LOG(WARNING) << me << ": no new weights " << protocol::SteadySeconds() - sent_at
                          << " s after the chunk of version " << used
                          << "; sending it again on new writers (" << resent << " resent so far)";
        RGMT_RETURN_IF_ERROR(RenewWriters());
        if (Status s = Send(); !s.ok())
          return s.code() == StatusCode::kCancelled ? StatusOr<bool>(false) : s;
        resend_at = protocol::SteadySeconds() +
                    std::max(cfg.runtime().timing().sync_resend_s(), 4 * round_trip_s);
      }
    }
    round_trip_s = protocol::SteadySeconds() - sent_at;
    m.freeze->ClearIfEndedBefore(sent_at);
    weights = next;
    InstallWeights(weights);
    if (num_bins > 0 && !AwaitFreshTable()) return false;
    wire::SamplingTable t;
    if (m.table_in->TakeLatest(&t)) InstallTable(t);
    return true;
  }

  // The table whose episodes reach the version before the installed weights, or (with a
  // warning) the one there is after runtime.timing.actor_timeout_s; false when stopped. Without it
  // after runtime.timing.sync_resend_s, the last report is sent again: a report written on writers
  // made anew (a resend) before they matched the coordinator is lost without an error, and
  // the coordinator then waits for it as this actor waits for the table (found by
  // tests/deploy/cluster/resume_identity_test.sh).
  bool AwaitFreshTable() {
    const double table_wait_s = cfg.runtime().timing().actor_timeout_s();
    const double start = protocol::SteadySeconds(), deadline = start + table_wait_s;
    const double resend_every = std::max(cfg.runtime().timing().sync_resend_s(), 4 * round_trip_s);
    double resend_at = start + resend_every;
    wire::SamplingTable t;
    bool fresh = table.through_version() >= weights.version() - 1;
    while (!fresh) {
      if (m.Stopped()) return false;
      if (m.table_in->Take(Seconds(0.02), &t) && InstallTable(t)) {
        fresh = table.through_version() >= weights.version() - 1;
      }
      if (!fresh && protocol::SteadySeconds() > resend_at) {
        RGMT_LOG(WARNING) << me << ": no sampling table with the episodes of version "
                          << weights.version() - 1 << " after " << protocol::SteadySeconds() - start
                          << " s; sending the report again";
        (void)m.report_out->Publish(report, Seconds(1.0));
        resend_at = protocol::SteadySeconds() + resend_every;
      }
      if (!fresh && protocol::SteadySeconds() > deadline) {
        RGMT_LOG(WARNING) << me << ": no sampling table with the episodes of version "
                          << weights.version() - 1 << " after " << table_wait_s
                          << " s; going on with version " << table.through_version();
        std::lock_guard<std::mutex> lock(m.mu);
        ++m.counters.table_waits_timed_out;
        break;
      }
    }
    return true;
  }

  // 4 (async). The newest weights and table, if any came.
  Status NextInputsAsync() {
    RGMT_RETURN_IF_ERROR(LearnerGone());
    wire::PolicyWeights next;
    if (m.weights_in->TakeLatest(&next) && (next.version() != weights.version() ||
                                            next.header().sender() != weights.header().sender())) {
      weights = next;
      InstallWeights(weights);
    }
    wire::SamplingTable t;
    if (m.table_in->TakeLatest(&t)) InstallTable(t);
    return OkStatus();
  }

  // 5. Let the last chunk and report reach their readers before the endpoints go away.
  void Finish() {
    m.state.store(wire::Heartbeat::STOPPING);
    (void)m.chunk_out->raw().Flush(Seconds(2.0));
    (void)m.report_out->raw().Flush(Seconds(2.0));
    RGMT_LOG(INFO) << me << ": stopped after " << m.chunks.load() << " chunks";
  }
};

Status ActorService::Run() {
  Impl& m = *impl_;
  std::thread heartbeat([&m] { m.HeartbeatLoop(); });
  struct JoinHeartbeat {
    Impl& m;
    std::thread& t;
    ~JoinHeartbeat() {
      m.state.store(wire::Heartbeat::STOPPING);
      {
        std::lock_guard<std::mutex> lock(m.mu);
        m.heartbeat_done = true;
      }
      m.cv.notify_all();
      t.join();
    }
  } join_heartbeat{m, heartbeat};

  Loop loop(m);
  RGMT_ASSIGN_OR_RETURN(const bool started, loop.WaitForFirstInputs());
  if (!started) return OkStatus();
  RGMT_RETURN_IF_ERROR(loop.BuildWorker());
  struct LogTimesOnReturn {
    const Loop& loop;
    ~LogTimesOnReturn() { RGMT_LOG(INFO) << loop.times.Line(loop.me, *loop.worker); }
  } log_times{loop};
  const bool sync = m.options.config.runtime().sync();
  while (!m.Stopped()) {
    RGMT_ASSIGN_OR_RETURN(const bool sent, loop.CollectAndSend());
    if (!sent) return OkStatus();
    const double t_wait = protocol::SteadySeconds();
    if (sync) {
      RGMT_ASSIGN_OR_RETURN(const bool next, loop.NextInputsSync());
      if (!next) return OkStatus();
    } else {
      RGMT_RETURN_IF_ERROR(loop.NextInputsAsync());
    }
    const double t_next = protocol::SteadySeconds();
    loop.times.wait_s += t_next - t_wait;
    if (t_next >= loop.times.next_log) {
      RGMT_LOG(INFO) << loop.times.Line(loop.me, *loop.worker);
      loop.times.next_log = t_next + 60;
    }
  }
  loop.Finish();
  return OkStatus();
}

}  // namespace rgmt::actor
