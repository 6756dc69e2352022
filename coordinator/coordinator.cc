#include "coordinator/coordinator.h"

#include <google/protobuf/text_format.h>

#include <map>
#include <mutex>
#include <thread>

#include "common/config/variant.h"
#include "common/motion/library.h"
#include "common/protocol/protocol.h"
#include "common/sim/sampler.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "common/util/log.h"

namespace rgmt::coordinator {
namespace {

using protocol::Inbox;
using Seconds = bus::Duration;

// Clip ids in the database are positions in AllClips(library); clips under 2 frames never play.
StatusOr<std::vector<int32_t>> ClipsOfSet(config::MotionSet set,
                                          const std::vector<motion::ClipRef>& all,
                                          store::RunDb* db) {
  std::vector<int32_t> out;
  if (set == config::MotionSet::kNone) return out;
  if (set == config::MotionSet::kFull) {
    for (size_t i = 0; i < all.size(); ++i) {
      if (all[i].num_frames >= 2) out.push_back(static_cast<int32_t>(i));
    }
    return out;
  }
  RGMT_ASSIGN_OR_RETURN(std::vector<store::ClipRow> rows, db->ListClips());
  const bool want_m =
      set == config::MotionSet::kMastered || set == config::MotionSet::kMasteredAndChallenging;
  const bool want_c =
      set == config::MotionSet::kChallenging || set == config::MotionSet::kMasteredAndChallenging;
  for (const store::ClipRow& r : rows) {
    if (r.id < 0 || r.id >= static_cast<int64_t>(all.size()) || all[r.id].num_frames < 2) continue;
    if ((want_m && r.set == store::ClipSet::kMastered) ||
        (want_c && r.set == store::ClipSet::kChallenging)) {
      out.push_back(static_cast<int32_t>(r.id));
    }
  }
  if (out.empty()) {
    return FailedPreconditionError(
        db->path() + ": no " + config::MotionSetName(set) +
        " clips; run `rgmt stratify --checkpoint CKPT --run-dir RUN` first");
  }
  return out;
}

// Records the library's motions and clips once (keeps an existing stratification).
Status RecordLibrary(const motion::MotionLibrary& lib, const std::vector<motion::ClipRef>& all,
                     store::RunDb* db) {
  RGMT_ASSIGN_OR_RETURN(std::vector<store::MotionRow> existing, db->ListMotions());
  if (!existing.empty()) return OkStatus();
  std::vector<store::MotionRow> motions;
  for (int m = 0; m < lib.motions_size(); ++m) {
    motions.push_back({m, lib.motions(m).name(), lib.motions(m).source(), lib.motions(m).fps(),
                       lib.motions(m).num_frames()});
  }
  RGMT_RETURN_IF_ERROR(db->UpsertMotions(motions));
  std::vector<store::ClipRow> clips;
  for (size_t i = 0; i < all.size(); ++i) {
    store::ClipRow r;
    r.id = static_cast<int64_t>(i);
    r.motion_id = all[i].motion;
    r.clip_index = all[i].clip;
    r.start_frame = all[i].start_frame;
    r.frames = all[i].num_frames;
    clips.push_back(r);
  }
  return db->UpsertClips(clips);
}

}  // namespace

struct CoordinatorService::Impl {
  CoordinatorOptions options;
  std::unique_ptr<protocol::HeaderStamper> stamper;
  std::unique_ptr<store::RunDb> db;
  std::vector<motion::ClipRef> all;
  uint32_t library_crc = 0;
  std::vector<int32_t> acq_clips, con_clips;
  std::unique_ptr<sim::BinSampler> sampler;
  std::vector<int64_t> visits, failures;

  std::unique_ptr<Inbox<wire::EpisodeReport>> reports_in;
  std::unique_ptr<Inbox<wire::Heartbeat>> heartbeats_in;
  std::unique_ptr<Inbox<wire::RunControl>> control_in;
  std::unique_ptr<bus::TypedPublisher<wire::SamplingTable>> table_out;

  protocol::LivenessTracker liveness{10.0};
  struct ActorInfo {
    std::string sender;                             // the incarnation these versions are of
    int64_t joined_at = 0;                          // learner version when it (re)started
    int64_t first_version = -1, last_version = -1;  // of its episode reports
    uint64_t last_report_sequence = 0;              // header sequence of the last report taken
    store::ActorRow row;
    bool dirty = true;
  };
  std::map<int, ActorInfo> actors;
  std::map<int64_t, std::map<int, wire::EpisodeReport>>
      pending;  // sync: version -> actor -> report
  int64_t through = -1;
  int64_t duplicate_reports = 0;  // reports an actor sent again (same header sequence), dropped
  int64_t learner_version = 0;    // from the learner's RunControl
  int64_t acquisition_episodes = 0;
  mutable std::mutex mu;
  CoordinatorCounters counters;

  void Fold(const wire::EpisodeReport& r) {
    std::vector<sim::EpisodeOutcome> outcomes;
    for (const wire::EpisodeSummary& e : r.episodes()) {
      if (e.role() != 0 || !sampler) continue;
      const int B = sampler->layout().num_bins();
      if ((e.start_bin() >= B || e.end_bin() >= B || e.end_bin() < e.start_bin() ||
           sampler->layout().bin_clip(e.start_bin()) != sampler->layout().bin_clip(e.end_bin()))) {
        RGMT_LOG(WARNING) << "coordinator: actor " << r.actor_id() << " reported bins "
                          << e.start_bin() << ".." << e.end_bin() << " outside one clip of the "
                          << B << "-bin table; ignored";
        continue;
      }
      outcomes.push_back({e.start_bin(), e.end_bin(), e.failed(), e.length()});
      ++visits[e.start_bin()];
      if (e.failed()) ++failures[e.end_bin()];
      ++acquisition_episodes;
    }
    if (!outcomes.empty()) sampler->RecordEpisodes(outcomes);
    std::lock_guard<std::mutex> lock(mu);
    ++counters.reports;
    counters.episodes = acquisition_episodes;
  }

  // Sync: folds every complete version, oldest first. Returns true if through advanced.
  bool FoldComplete() {
    bool advanced = false;
    while (!pending.empty()) {
      auto it = pending.begin();
      const int64_t v = it->first;
      bool complete = true;
      // Expected: live actors that run (or, before their first report, will run) version v
      // or an older one. An actor that joined at a later version is not waited for.
      for (const auto& [id, info] : actors) {
        if (!liveness.alive(id)) continue;
        const int64_t joined = info.first_version >= 0 ? info.first_version : info.joined_at;
        if (joined <= v && info.last_version < v) complete = false;
      }
      if (!complete) break;
      for (const auto& [id, r] : it->second) Fold(r);
      pending.erase(it);
      if (v > through) {
        through = v;
        advanced = true;
      }
    }
    return advanced;
  }

  Status PublishTable() {
    wire::SamplingTable t;
    stamper->Stamp(protocol::kSampling, t.mutable_header());
    t.set_through_version(through);
    t.set_library_crc(library_crc);
    t.set_library_clips(static_cast<int>(all.size()));
    for (int32_t c : acq_clips) t.add_acquisition_clips(c);
    for (int32_t c : con_clips) t.add_consolidation_clips(c);
    if (sampler) {
      for (double p : sampler->probabilities()) t.add_probabilities(p);
    }
    t.set_episodes(acquisition_episodes);
    RGMT_RETURN_IF_ERROR(table_out->Publish(t, Seconds(0)));
    std::lock_guard<std::mutex> lock(mu);
    ++counters.tables;
    counters.through_version = through;
    return OkStatus();
  }

  Status WriteBins() {
    if (!sampler) return OkStatus();
    std::vector<store::BinRow> bins;
    const sim::BinLayout& l = sampler->layout();
    const double now = protocol::UnixTime();
    for (int b = 0; b < l.num_bins(); ++b) {
      store::BinRow r;
      r.clip_id = acq_clips[l.bin_clip(b)];
      r.bin_index = b - l.first_bin(l.bin_clip(b));
      r.global_bin = b;
      r.role = "acquisition";
      r.ema = sampler->ema()[b];
      r.probability = sampler->probabilities()[b];
      r.visits = visits[b];
      r.failures = failures[b];
      r.updated = now;
      bins.push_back(r);
    }
    return db->UpsertBins(bins);
  }

  Status WriteActors() {
    std::vector<store::ActorRow> rows;
    for (auto& [id, info] : actors) {
      if (!info.dirty) continue;
      rows.push_back(info.row);
      info.dirty = false;
    }
    return rows.empty() ? OkStatus() : db->UpsertActors(rows);
  }

  // A restarted actor (another sender) starts its versions afresh, and is expected from the
  // learner's current version on (it will receive those weights).
  void NewIncarnation(ActorInfo* a, const std::string& sender) {
    if (a->sender == sender) return;
    a->sender = sender;
    a->joined_at = learner_version;
    a->first_version = a->last_version = -1;
    a->last_report_sequence = 0;
  }

  ActorInfo& Actor(int id) {
    auto [it, inserted] = actors.try_emplace(id);
    if (inserted) {
      it->second.row.actor_id = std::to_string(id);
      it->second.row.first_seen = protocol::UnixTime();
    }
    return it->second;
  }
};

CoordinatorService::CoordinatorService(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CoordinatorService::~CoordinatorService() = default;

StatusOr<std::unique_ptr<CoordinatorService>> CoordinatorService::Create(
    const CoordinatorOptions& options, bus::Bus* bus) {
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.options = options;
  const config::RunConfig& cfg = options.config;
  m.liveness = protocol::LivenessTracker(cfg.runtime().timing().actor_timeout_s());
  m.stamper = std::make_unique<protocol::HeaderStamper>(bus->run_id(),
                                                        protocol::MakeSenderId("coordinator"));
  RGMT_RETURN_IF_ERROR(MakeDirs(options.run_dir));
  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib, motion::LoadConfiguredLibrary(cfg.motions()));
  m.all = motion::AllClips(lib);
  m.library_crc = protocol::LibraryCrc(m.all);
  RGMT_ASSIGN_OR_RETURN(m.db,
                        store::RunDb::Open(options.run_dir + "/run.db", store::Mode::kReadWrite));
  std::string cfg_text;
  google::protobuf::TextFormat::PrintToString(cfg, &cfg_text);
  RGMT_RETURN_IF_ERROR(
      m.db->UpsertRun({cfg.run_id(), protocol::UnixTime(), cfg_text, static_cast<int>(cfg.stage()),
                       config::Variant_Name(cfg.variant())}));
  RGMT_RETURN_IF_ERROR(RecordLibrary(lib, m.all, m.db.get()));
  RGMT_ASSIGN_OR_RETURN(config::VariantSettings settings,
                        config::SettingsForVariant(cfg.variant(), cfg.pace()));
  RGMT_ASSIGN_OR_RETURN(m.acq_clips, ClipsOfSet(settings.acquisition_set, m.all, m.db.get()));
  RGMT_ASSIGN_OR_RETURN(m.con_clips, ClipsOfSet(settings.consolidation_set, m.all, m.db.get()));
  if (settings.acquisition_fraction > 0 && m.acq_clips.empty()) {
    return FailedPreconditionError(
        "no acquisition clips: the motion library has no clip of 2 frames or more");
  }
  if (!m.acq_clips.empty()) {
    std::vector<int> frames;
    for (int32_t c : m.acq_clips) frames.push_back(m.all[c].num_frames);
    const double fps =
        1.0 / (cfg.env().control().physics_dt_s() * cfg.env().control().decimation());
    m.sampler = std::make_unique<sim::BinSampler>(
        sim::BinLayout(frames, fps, cfg.sampling().bin_duration_s()),
        sim::SamplingOptions::FromConfig(cfg.sampling()));
    const int B = m.sampler->layout().num_bins();
    m.visits.assign(B, 0);
    m.failures.assign(B, 0);
    // A restarted coordinator continues from the stored EMAs when the bins still match.
    RGMT_ASSIGN_OR_RETURN(std::vector<store::BinRow> stored, m.db->ListBins("acquisition"));
    bool match = static_cast<int>(stored.size()) == B;
    for (int b = 0; match && b < B; ++b) {
      match = stored[b].global_bin == b &&
              stored[b].clip_id == m.acq_clips[m.sampler->layout().bin_clip(b)];
    }
    if (match) {
      std::vector<double> ema(B);
      for (int b = 0; b < B; ++b) {
        ema[b] = stored[b].ema;
        m.visits[b] = stored[b].visits;
        m.failures[b] = stored[b].failures;
      }
      m.sampler->SetEma(std::move(ema));
      RGMT_LOG(INFO) << "coordinator: continuing from the " << B << " stored bin EMAs of "
                     << m.db->path();
    }
  }
  RGMT_ASSIGN_OR_RETURN(m.reports_in,
                        Inbox<wire::EpisodeReport>::Create(*bus, protocol::kEpisodes, 256,
                                                           protocol::CheckEpisodeReport));
  RGMT_ASSIGN_OR_RETURN(
      m.heartbeats_in,
      Inbox<wire::Heartbeat>::Create(*bus, protocol::kHeartbeats, 1024, protocol::CheckHeartbeat));
  RGMT_ASSIGN_OR_RETURN(m.control_in, Inbox<wire::RunControl>::Create(*bus, protocol::kControl,
                                                                      protocol::kControlQueue,
                                                                      protocol::CheckRunControl));
  RGMT_ASSIGN_OR_RETURN(m.table_out, protocol::MakePublisher(*bus, protocol::kSampling));
  RGMT_LOG(INFO) << "coordinator: " << m.db->path() << ", " << m.acq_clips.size()
                 << " acquisition clips (" << (m.sampler ? m.sampler->layout().num_bins() : 0)
                 << " bins), " << m.con_clips.size() << " consolidation clips";
  return std::unique_ptr<CoordinatorService>(new CoordinatorService(std::move(impl)));
}

CoordinatorCounters CoordinatorService::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  CoordinatorCounters c = impl_->counters;
  c.refused = static_cast<int64_t>(impl_->reports_in->refusals().total() +
                                   impl_->heartbeats_in->refusals().total() +
                                   impl_->control_in->refusals().total());
  return c;
}

// Run's steps.
struct CoordinatorService::Loop {
  Impl& m;
  const config::RuntimeConfig& rt;
  const bool sync;

  // The actors' heartbeats into their rows (host, pid, envs, version, state).
  void TakeHeartbeats(double now) {
    wire::Heartbeat h;
    while (m.heartbeats_in->Take(Seconds(0), &h)) {
      m.liveness.Seen(h.actor_id(), now);
      Impl::ActorInfo& a = m.Actor(h.actor_id());
      if (a.row.state != store::ActorState::kAlive) {
        RGMT_LOG(INFO) << "coordinator: actor " << h.actor_id() << " is back (" << h.host()
                       << " pid " << h.pid() << ")";
      }
      a.row.host = h.host();
      a.row.pid = h.pid();
      a.row.envs = h.num_envs();
      a.row.role_summary = "acquisition:" + std::to_string(h.num_acquisition()) +
                           " consolidation:" + std::to_string(h.num_consolidation());
      a.row.last_heartbeat = h.header().wall_time();
      a.row.policy_version = h.policy_version();
      m.NewIncarnation(&a, h.header().sender());
      a.row.state = h.state() == wire::Heartbeat::STOPPING ? store::ActorState::kStopped
                                                           : store::ActorState::kAlive;
      a.dirty = true;
    }
  }

  // The actors' episode reports: folded at once (async, or a version already complete), or
  // held until every live actor's report of their version is in (sync). True if the table
  // changed.
  bool TakeReports(double now) {
    bool changed = false;
    wire::EpisodeReport r;
    while (m.reports_in->Take(Seconds(0), &r)) {
      m.liveness.Seen(r.actor_id(), now);
      Impl::ActorInfo& a = m.Actor(r.actor_id());
      m.NewIncarnation(&a, r.header().sender());
      if (r.header().sequence() <= a.last_report_sequence) {
        // Sent again by the actor (the same message: actor_service.cc, sync_resend_s), or
        // older than one already taken from this incarnation.
        ++m.duplicate_reports;
        continue;
      }
      a.last_report_sequence = r.header().sequence();
      if (a.first_version < 0) a.first_version = r.policy_version();
      a.last_version = std::max(a.last_version, r.policy_version());
      if (!sync || r.policy_version() <= m.through) {
        m.Fold(r);
        m.through = std::max(m.through, r.policy_version());
        changed = true;
      } else {
        m.pending[r.policy_version()][r.actor_id()] = r;
      }
    }
    return changed;
  }

  // Actors silent for runtime.timing.actor_timeout_s are marked lost (once).
  void MarkLost(double now) {
    for (int id : m.liveness.Update(now)) {
      Impl::ActorInfo& a = m.Actor(id);
      if (a.row.state == store::ActorState::kStopped) continue;
      RGMT_LOG(WARNING) << "coordinator: actor " << id << " lost (silent for "
                        << rt.timing().actor_timeout_s() << " s)";
      a.row.state = store::ActorState::kLost;
      a.dirty = true;
      std::lock_guard<std::mutex> lock(m.mu);
      ++m.counters.lost;
    }
  }

  // The last bins, and every actor still alive marked stopped.
  Status Finish() {
    RGMT_RETURN_IF_ERROR(m.WriteBins());
    for (auto& [id, a] : m.actors) {
      if (a.row.state == store::ActorState::kAlive) {
        a.row.state = store::ActorState::kStopped;
        a.dirty = true;
      }
    }
    RGMT_RETURN_IF_ERROR(m.WriteActors());
    RGMT_LOG(INFO) << "coordinator: stopped; " << m.acquisition_episodes
                   << " acquisition episodes folded in"
                   << (m.duplicate_reports > 0 ? ", " + std::to_string(m.duplicate_reports) +
                                                     " reports sent twice dropped"
                                               : std::string());
    return OkStatus();
  }
};

Status CoordinatorService::Run() {
  Impl& m = *impl_;
  Loop loop{m, m.options.config.runtime(), m.options.config.runtime().sync()};
  const config::RuntimeConfig& rt = loop.rt;
  RGMT_RETURN_IF_ERROR(m.PublishTable());
  double last_publish = protocol::SteadySeconds(), last_write = 0;
  bool stop = false;
  protocol::PeerWatch learner_watch(rt.timing().peer_lost_s());
  while (!stop) {
    if (m.options.stop != nullptr && m.options.stop->load()) break;
    wire::RunControl c;
    if (protocol::TakeControl(*m.control_in, &c, &stop)) m.learner_version = c.learner_version();
    const double now = protocol::SteadySeconds();
    if (learner_watch.Lost(m.control_in->NumMatched(), now)) {
      RGMT_RETURN_IF_ERROR(m.WriteBins());
      return AbortedError(
          "coordinator: the learner is gone: no writer of its control topic on the bus for " +
          std::to_string(static_cast<int>(learner_watch.since(now))) +
          " s (runtime.timing.peer_lost_s); exiting");
    }
    loop.TakeHeartbeats(now);
    bool changed = loop.TakeReports(now);
    loop.MarkLost(now);
    if (loop.sync && m.FoldComplete()) changed = true;
    if (changed || now - last_publish >= rt.timing().sampling_publish_period_s()) {
      RGMT_RETURN_IF_ERROR(m.PublishTable());
      last_publish = now;
    }
    if (now - last_write >= rt.timing().sampling_publish_period_s()) {
      RGMT_RETURN_IF_ERROR(m.WriteBins());
      RGMT_RETURN_IF_ERROR(m.WriteActors());
      last_write = now;
    }
    if (!changed) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return loop.Finish();
}

}  // namespace rgmt::coordinator
