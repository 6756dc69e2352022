#include "learner/learner_service.h"

#include <google/protobuf/text_format.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <thread>

#include "common/config/variant.h"
#include "common/env/layout.h"
#include "common/env/reward.h"
#include "common/eval/evaluate.h"
#include "common/metrics_log/metrics_logger.h"
#include "common/motion/library.h"
#include "common/nn/network_io.h"
#include "common/protocol/protocol.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "common/util/log.h"
#include "learner/learner_ranks.h"
#include "learner/update_engine.h"

namespace rgmt::learner {
namespace {

using protocol::Inbox;
using Seconds = bus::Duration;
std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

// A float32 matrix view of a chunk field (the bytes were size-checked by CheckChunk).
Eigen::Map<const Eigen::MatrixXf> FloatMatrix(const std::string& bytes, int rows, int cols) {
  return Eigen::Map<const Eigen::MatrixXf>(reinterpret_cast<const float*>(bytes.data()), rows,
                                           cols);
}
Eigen::Map<const Eigen::VectorXf> FloatVector(const std::string& bytes, int n) {
  return Eigen::Map<const Eigen::VectorXf>(reinterpret_cast<const float*>(bytes.data()), n);
}
std::span<const uint8_t> Bytes(const std::string& bytes, size_t offset, size_t n) {
  return {reinterpret_cast<const uint8_t*>(bytes.data()) + offset, n};
}
std::span<const int32_t> Ints(const std::string& bytes, size_t offset, size_t n) {
  return {reinterpret_cast<const int32_t*>(bytes.data()) + offset, n};
}

}  // namespace

std::string CheckpointPath(const std::string& run_dir, int64_t update) {
  char name[64];
  std::snprintf(name, sizeof(name), "ckpt_%06lld.rgmtw", static_cast<long long>(update));
  return run_dir + "/checkpoints/" + name;
}

std::string LatestCheckpointPath(const std::string& run_dir) {
  return run_dir + "/checkpoints/latest.rgmtw";
}

struct LearnerService::Impl {
  LearnerServiceOptions options;
  config::VariantSettings settings;
  std::unique_ptr<protocol::HeaderStamper> stamper;
  std::shared_ptr<const motion::MotionLibrary> library;
  std::vector<motion::ClipRef> all;
  uint32_t library_crc = 0;
  nn::PolicyIo io;
  int critic_dim = 0;
  std::unique_ptr<UpdateEngine> learner;
  std::unique_ptr<store::RunDb> db;
  std::unique_ptr<metrics_log::MetricsLogger> logger;

  std::unique_ptr<Inbox<wire::TrajectoryChunk>> chunks_in;
  std::unique_ptr<Inbox<wire::SamplingTable>> tables_in;
  std::unique_ptr<Inbox<wire::Heartbeat>> heartbeats_in;
  std::unique_ptr<bus::TypedPublisher<wire::PolicyWeights>> weights_out;
  std::unique_ptr<bus::TypedPublisher<wire::RunControl>> control_out;

  protocol::LivenessTracker liveness{10.0};
  std::map<int64_t, wire::SamplingTable> tables;  // by through_version, the last few
  wire::SamplingTable latest_table;
  int64_t stale_chunks = 0;
  int64_t straggler_batches = 0;  // sync batches that went on without a live actor
  IngestStats ingest;
  int64_t target = 0;

  bool Stopped() const { return options.stop != nullptr && options.stop->load(); }

  // Each actor's last heartbeat, when it came and when its step counter last moved (steady
  // seconds), for the no-progress error and the stuck-rollout warning.
  struct Heard {
    wire::Heartbeat heartbeat;
    double at = 0;
    double steps_moved_at = 0;
    bool warned_stuck = false;
  };
  std::map<int, Heard> last_heartbeats;

  void TakeHeartbeat(const wire::Heartbeat& h, double now) {
    if (h.state() != wire::Heartbeat::STOPPING) liveness.Seen(h.actor_id(), now);
    auto [it, first] = last_heartbeats.try_emplace(h.actor_id());
    Heard& heard = it->second;
    if (first || h.steps() != heard.heartbeat.steps() || h.state() != wire::Heartbeat::COLLECTING) {
      heard.steps_moved_at = now;
      heard.warned_stuck = false;
    }
    heard.heartbeat = h;
    heard.at = now;
    // Collecting, heartbeating, and no env step for the straggler bound: the rollout itself
    // is stuck (the heartbeat thread lives on). Said once per stall.
    const double still = now - heard.steps_moved_at;
    if (!heard.warned_stuck &&
        still > options.config.runtime().timing().sync_straggler_timeout_s()) {
      heard.warned_stuck = true;
      RGMT_LOG(WARNING)
          << "learner: actor " << h.actor_id() << " heartbeats but took no env step for "
          << Fmt("%.0f", still) << " s while COLLECTING (at " << h.steps()
          << " steps; runtime.timing.sync_straggler_timeout_s): its rollout is stuck; see its "
             "log on "
          << h.host() << " (pid " << h.pid() << ")";
    }
  }

  void PollSideChannels(double now) {
    wire::Heartbeat h;
    while (heartbeats_in->Take(Seconds(0), &h)) TakeHeartbeat(h, now);
    wire::SamplingTable t;
    while (tables_in->Take(Seconds(0), &t)) {
      tables[t.through_version()] = t;
      latest_table = t;
      while (tables.size() > 64) tables.erase(tables.begin());
    }
    for (int id : liveness.Update(now)) {
      RGMT_LOG(WARNING) << "learner: actor " << id << " lost (silent for "
                        << options.config.runtime().timing().actor_timeout_s()
                        << " s); batches go on without it";
    }
  }

  double last_republish_s = -1e9;  // GatherBatch: weights sent again for a stale chunk

  Status PublishWeights() {
    wire::PolicyWeights w;
    stamper->Stamp(protocol::kWeights, w.mutable_header());
    w.set_version(learner->version());
    w.set_num_params(static_cast<int>(learner->policy().num_params()));
    protocol::PackArray(learner->policy().params().data(), learner->policy().params().size(),
                        w.mutable_params());
    RGMT_RETURN_IF_ERROR(weights_out->Publish(w, Seconds(0)));
    return PublishControl(wire::RunControl::RUN);
  }

  Status PublishControl(wire::RunControl::Command command) {
    wire::RunControl c;
    stamper->Stamp(protocol::kControl, c.mutable_header());
    c.set_command(command);
    c.set_learner_version(learner ? learner->version() : 0);
    c.set_target_version(target);
    return control_out->Publish(c, Seconds(0));
  }

  Status CheckChunkFits(const wire::TrajectoryChunk& c) const {
    if (c.obs_dim() != io.obs_dim() || c.critic_dim() != critic_dim ||
        c.action_dim() != io.action_dim || c.horizon() != options.config.ppo().horizon()) {
      return InvalidArgumentError(
          "chunk of actor " + std::to_string(c.actor_id()) + " has dims " +
          std::to_string(c.obs_dim()) + "/" + std::to_string(c.critic_dim()) + "/" +
          std::to_string(c.action_dim()) + " x " + std::to_string(c.horizon()) +
          " steps; this learner takes " + std::to_string(io.obs_dim()) + "/" +
          std::to_string(critic_dim) + "/" + std::to_string(io.action_dim) + " x " +
          std::to_string(options.config.ppo().horizon()) + " (another config?)");
    }
    return OkStatus();
  }

  // What every actor last said, for a run that makes no progress.
  std::string LastHeard(double now) const {
    if (last_heartbeats.empty()) return "no actor has sent a heartbeat";
    std::string out = "actors last heard:";
    for (const auto& [id, heard] : last_heartbeats) {
      const wire::Heartbeat& h = heard.heartbeat;
      out += (out.back() == ':' ? " actor " : "; actor ") + std::to_string(id) + " " +
             wire::Heartbeat::State_Name(h.state()) + " at version " +
             std::to_string(h.policy_version()) + ", " + std::to_string(h.chunks()) +
             " chunks sent, " + std::to_string(h.steps()) + " env steps (the last " +
             Fmt("%.1f", now - heard.steps_moved_at) + " s ago), heard " +
             Fmt("%.1f", now - heard.at) + " s ago (" + h.host() + " pid " +
             std::to_string(h.pid()) + ")";
    }
    return out;
  }

  // One batch being gathered: the chunks taken so far, by actor.
  struct BatchWait {
    int64_t version = 0;
    double start = 0;
    double last_note = 0;
    std::map<int, std::vector<wire::TrajectoryChunk>> got;
    int64_t count = 0;
    double first_chunk_at = -1;
    double last_taken = 0;  // the wait's start, then its last chunk taken
  };

  // Gathers one batch (see the header); false if stopped first; kDeadlineExceeded when no
  // chunk was taken for runtime.timing.no_progress_s.
  StatusOr<bool> GatherBatch(std::vector<wire::TrajectoryChunk>* batch, bool first) {
    const config::RuntimeConfig& rt = options.config.runtime();
    BatchWait w;
    w.version = learner->version();
    w.start = protocol::SteadySeconds();
    w.last_note = w.start;
    w.last_taken = w.start;
    wire::TrajectoryChunk c;
    for (;;) {
      if (Stopped()) return false;
      const double now = protocol::SteadySeconds();
      PollSideChannels(now);
      if (!options.ingest_only && now - w.last_taken > rt.timing().no_progress_s()) {
        return DeadlineExceededError("learner: no chunk from any actor for " +
                                     std::to_string(static_cast<int>(now - w.last_taken)) +
                                     " s while waiting for version " + std::to_string(w.version) +
                                     " (runtime.timing.no_progress_s); " + LastHeard(now));
      }
      if (chunks_in->Take(Seconds(0.02), &c)) Offer(&c, now, &w);
      if (options.ingest_only) {
        if (protocol::SteadySeconds() - w.start >= options.ingest_seconds) break;
        w.got.clear();
        continue;
      }
      if (Ready(first, &w)) break;
      if (protocol::SteadySeconds() - w.last_note > 30) {
        w.last_note = protocol::SteadySeconds();
        RGMT_LOG(INFO) << "learner: waiting for chunks of version " << w.version << " ("
                       << w.got.size() << " of " << liveness.Alive().size()
                       << " live actors delivered)";
      }
    }
    batch->clear();
    for (auto& [id, v] : w.got) {
      for (wire::TrajectoryChunk& x : v) batch->push_back(std::move(x));
    }
    return true;
  }

  // A chunk taken from the bus: refused when it does not fit, dropped when of another
  // version than the batch allows, else added to the batch (*c is then reset).
  void Offer(wire::TrajectoryChunk* c, double now, BatchWait* w) {
    const config::RuntimeConfig& rt = options.config.runtime();
    const bool sync = rt.sync();
    liveness.Seen(c->actor_id(), protocol::SteadySeconds());
    const Status fits = CheckChunkFits(*c);
    const int64_t lag = w->version - c->policy_version();
    if (!fits.ok()) {
      RGMT_LOG(WARNING) << "learner: refused a chunk: " << fits.message();
      return;
    }
    if (sync ? lag != 0 : (lag < 0 || lag > rt.max_policy_lag())) {
      DropStale(*c, lag, now, w->version);
      return;
    }
    w->last_taken = protocol::SteadySeconds();
    ingest.chunks += 1;
    ingest.bytes += static_cast<int64_t>(c->ByteSizeLong());
    ingest.samples += static_cast<int64_t>(c->num_envs()) * c->horizon();
    auto& v = w->got[c->actor_id()];
    if (w->got.size() == 1 && v.empty()) w->first_chunk_at = protocol::SteadySeconds();
    if (sync) v.clear();  // one per actor and version
    v.push_back(std::move(*c));
    ++w->count;
    *c = wire::TrajectoryChunk();
  }

  void DropStale(const wire::TrajectoryChunk& c, int64_t lag, double now, int64_t version) {
    if (++stale_chunks <= 10 || stale_chunks % 100 == 0) {
      RGMT_LOG(INFO) << "learner: dropped a chunk of actor " << c.actor_id() << " at version "
                     << c.policy_version() << " (learner at " << version << "; " << stale_chunks
                     << " dropped so far)";
    }
    // Sync: an older chunk means its actor never got this version's weights (seen after a
    // pause longer than the DDS lease: the rematched reader is not always given the last
    // sample again). Publishing them again, at most once a second, gets it going.
    if (options.config.runtime().sync() && lag > 0 && now - last_republish_s >= 1.0) {
      last_republish_s = now;
      RGMT_LOG(INFO) << "learner: weights of version " << version << " sent again for actor "
                     << c.actor_id();
      if (Status s = PublishWeights(); !s.ok()) {
        RGMT_LOG(WARNING) << "learner: publishing weights again: " << s.message();
      }
    }
  }

  // Sync: a chunk from every live actor (at start-up, from every launched one for up to
  // 3 actor_timeout_s); sync_straggler_timeout_s after the first chunk the batch goes on
  // without the silent ones. Async: as many chunks as live actors.
  bool Ready(bool first, BatchWait* w) {
    const config::RuntimeConfig& rt = options.config.runtime();
    const bool sync = rt.sync();
    const std::vector<int> alive = liveness.Alive();
    bool ready = false;
    if (sync) {
      ready = !w->got.empty();
      for (int id : alive) ready = ready && w->got.count(id) > 0;
    } else {
      ready = w->count >= std::max<int64_t>(1, static_cast<int64_t>(alive.size()));
    }
    if (ready && first && rt.num_actors() > 0 && static_cast<int>(alive.size()) < rt.num_actors() &&
        protocol::SteadySeconds() - w->start < 3 * rt.timing().actor_timeout_s()) {
      ready = false;  // start-up: let every launched actor join the first batch
    }
    if (!ready && sync && w->first_chunk_at >= 0 &&
        protocol::SteadySeconds() - w->first_chunk_at > rt.timing().sync_straggler_timeout_s()) {
      // Live (heartbeats) but no chunk: the batch goes on without them.
      std::string missing;
      for (int id : alive) {
        if (w->got.count(id) == 0) missing += (missing.empty() ? "" : ", ") + std::to_string(id);
      }
      ++straggler_batches;
      RGMT_LOG(WARNING) << "learner: version " << w->version << " goes on without actor(s) "
                        << missing << ": alive but no chunk "
                        << rt.timing().sync_straggler_timeout_s()
                        << " s after the first (runtime.timing.sync_straggler_timeout_s; "
                        << straggler_batches << " such batch(es) so far)";
      return true;
    }
    return ready;
  }
};

LearnerService::LearnerService(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LearnerService::~LearnerService() = default;

IngestStats LearnerService::ingest() const { return impl_->ingest; }

StatusOr<std::unique_ptr<LearnerService>> LearnerService::Create(
    const LearnerServiceOptions& options, bus::Bus* bus) {
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.options = options;
  const config::RunConfig& cfg = options.config;
  const std::string& dir = options.run_dir;
  RGMT_ASSIGN_OR_RETURN(m.settings, config::SettingsForVariant(cfg.variant(), cfg.pace()));
  const bool can_resume = options.resume && std::filesystem::exists(LatestCheckpointPath(dir));
  if (m.settings.init_from_base && options.from_checkpoint.empty() && !can_resume) {
    return InvalidArgumentError(std::string("variant ") + config::Variant_Name(cfg.variant()) +
                                " starts from pi_base: give --from CKPT (a Stage I checkpoint)");
  }
  m.liveness = protocol::LivenessTracker(cfg.runtime().timing().actor_timeout_s());
  m.stamper =
      std::make_unique<protocol::HeaderStamper>(bus->run_id(), protocol::MakeSenderId("learner"));
  RGMT_RETURN_IF_ERROR(MakeDirs(dir + "/checkpoints"));
  // A learner killed while writing a checkpoint leaves its temp file; this one is the folder's
  // only writer.
  RGMT_ASSIGN_OR_RETURN(const int stale, RemoveStaleTempFiles(dir + "/checkpoints"));
  if (stale > 0) {
    RGMT_LOG(INFO) << "learner: removed " << stale << " temp file(s) of an interrupted checkpoint";
  }
  std::string cfg_text;
  google::protobuf::TextFormat::PrintToString(cfg, &cfg_text);
  RGMT_RETURN_IF_ERROR(WriteFileAtomic(dir + "/config.textproto", cfg_text));
  RGMT_ASSIGN_OR_RETURN(motion::MotionLibrary lib, motion::LoadConfiguredLibrary(cfg.motions()));
  m.library = std::make_shared<const motion::MotionLibrary>(std::move(lib));
  m.all = motion::AllClips(*m.library);
  m.library_crc = protocol::LibraryCrc(m.all);
  m.io.history_length = cfg.env().observation().history_length();
  m.io.ref_tokens = 2 * cfg.env().observation().ref_half_window() + 1;
  m.critic_dim =
      env::ObsLayout{m.io.history_length, cfg.env().observation().ref_half_window()}.critic_dim();

  const int num_clips = static_cast<int>(m.all.size());
  const uint32_t crc = m.library_crc;
  // Room for two chunks per expected actor: actors block (back-pressure) beyond that.
  const int queue = std::max(8, 2 * std::max(1, cfg.runtime().num_actors()));
  RGMT_ASSIGN_OR_RETURN(m.chunks_in,
                        Inbox<wire::TrajectoryChunk>::Create(*bus, protocol::kTrajectories, queue,
                                                             protocol::CheckChunk));
  RGMT_ASSIGN_OR_RETURN(m.tables_in, Inbox<wire::SamplingTable>::Create(
                                         *bus, protocol::kSampling, 4,
                                         [num_clips, crc](const wire::SamplingTable& t) {
                                           return protocol::CheckSamplingTable(t, num_clips, crc);
                                         }));
  RGMT_ASSIGN_OR_RETURN(
      m.heartbeats_in,
      Inbox<wire::Heartbeat>::Create(*bus, protocol::kHeartbeats, 1024, protocol::CheckHeartbeat));
  RGMT_ASSIGN_OR_RETURN(m.weights_out, protocol::MakePublisher(*bus, protocol::kWeights));
  RGMT_ASSIGN_OR_RETURN(m.control_out, protocol::MakePublisher(*bus, protocol::kControl));
  return std::unique_ptr<LearnerService>(new LearnerService(std::move(impl)));
}

namespace {

// One update's batch as it went into the storage: its size and what its episodes and reward
// terms say.
struct BatchSummary {
  int envs = 0;
  double ep_len = 0, ep_ret = 0, succ = 0, ended = 0, acq_reward = 0;
  int64_t acq_steps = 0, term_count = 0;
  std::array<double, env::kNumRewardTerms> terms{};
};

struct EvalPoint {
  double success = std::nan(""), mpjpe = std::nan("");
};

// Where one update's wall time went: waiting for its batch, and the update with its weights.
struct UpdateTiming {
  double wait_s = 0, update_s = 0;
  int64_t samples = 0;
  double samples_per_s() const { return samples / std::max(1e-9, wait_s + update_s); }
};

}  // namespace

// LearnerService::Run's phases; they share the Impl's state.
struct LearnerService::Phases {
  explicit Phases(Impl& impl) : m(impl), cfg(impl.options.config), dir(impl.options.run_dir) {}

  Impl& m;
  const config::RunConfig& cfg;
  const std::string& dir;
  LearnerRanks* ranks = nullptr;
  int num_bins = 1;
  wire::SamplingTable first_table;
  std::vector<motion::ClipRef> generalist_clips, specialist_clips;
  int64_t last_checkpoint = -1;

  // 1. The coordinator's first table: the clip sets and the acquisition bins (STAR's B).
  // false (with OK) when stopped first.
  StatusOr<bool> WaitForFirstTable() {
    double last_note = protocol::SteadySeconds();
    const double wait_from = last_note;
    while (m.latest_table.header().sequence() == 0) {
      if (m.Stopped()) return false;
      if (const double waited = protocol::SteadySeconds() - wait_from;
          waited > cfg.runtime().timing().peer_wait_s()) {
        return UnavailableError("learner: no sampling table from the coordinator in " +
                                std::to_string(static_cast<int>(waited)) +
                                " s (runtime.timing.peer_wait_s): discovery or authentication "
                                "never completed; exiting for "
                                "a fresh participant");
      }
      m.PollSideChannels(protocol::SteadySeconds());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (protocol::SteadySeconds() - last_note > 10) {
        last_note = protocol::SteadySeconds();
        RGMT_LOG(INFO) << "learner: waiting for the coordinator's sampling table";
      }
    }
    first_table = m.latest_table;
    num_bins = std::max(1, first_table.probabilities_size());
    return true;
  }

  // 2. The learner, restored (--resume), initialised from pi_base (Stage II) or fresh; the
  // target version; the other ranks; run.db and the metrics logs.
  Status BuildLearner() {
    LearnerOptions lo;
    lo.config = cfg;
    lo.io = m.io;
    lo.critic_dim = m.critic_dim;
    lo.num_envs = std::max(1, cfg.runtime().num_actors()) * cfg.runtime().envs_per_actor();
    lo.num_acquisition_bins = num_bins;
    lo.inspect_update = m.options.inspect_update;
    lo.inspect_path = dir + "/inspect_" + std::to_string(m.options.inspect_update) + ".json";
    ranks = m.options.ranks != nullptr && m.options.ranks->size() > 1 ? m.options.ranks : nullptr;
    lo.group = ranks;
    RGMT_ASSIGN_OR_RETURN(m.learner, MakeUpdateEngine(lo));
    UpdateEngine& learner = *m.learner;
    const std::string latest = LatestCheckpointPath(dir);
    if (m.options.resume && std::filesystem::exists(latest)) {
      RGMT_ASSIGN_OR_RETURN(nn::WeightsFile ckpt, nn::ReadWeightsFile(latest));
      RGMT_RETURN_IF_ERROR(learner.Restore(ckpt, latest));
      RGMT_LOG(INFO) << "learner: resumed from " << latest << " at update " << learner.version();
    } else if (!m.options.from_checkpoint.empty()) {
      RGMT_ASSIGN_OR_RETURN(nn::WeightsFile base, nn::ReadWeightsFile(m.options.from_checkpoint));
      RGMT_RETURN_IF_ERROR(learner.InitFromBase(base, m.options.from_checkpoint));
      RGMT_LOG(INFO) << "learner: initialised from pi_base " << m.options.from_checkpoint;
    } else if (m.options.resume) {
      RGMT_LOG(INFO) << "learner: no checkpoint in " << dir << ": starting fresh";
    }
    last_checkpoint = std::filesystem::exists(latest) ? learner.version() : -1;
    m.target = m.options.until >= 0        ? m.options.until
               : m.options.iterations >= 0 ? learner.version() + m.options.iterations
                                           : cfg.ppo().max_iterations();
    if (ranks != nullptr) {
      ranks->SendInit(lo, learner);
      RGMT_LOG(INFO) << "learner: " << ranks->size()
                     << " MPI ranks share each update's gradient slots";
    }
    RGMT_ASSIGN_OR_RETURN(m.db, store::RunDb::Open(dir + "/run.db", store::Mode::kReadWrite));
    RGMT_ASSIGN_OR_RETURN(m.logger, metrics_log::MetricsLogger::Create({dir, true, true, false}));
    PlanEvaluation();
    return OkStatus();
  }

  // Evaluation during training (Sec. "Acquisition and Retention Training Dynamics"): every
  // eval.every_updates, the current policy on a fixed sample of clips. Generalist = the
  // consolidation set D_m (Stage I: the whole library), specialist = the acquisition set D_c.
  void PlanEvaluation() {
    auto sample_clips = [&](const google::protobuf::RepeatedField<int32_t>& from) {
      std::vector<motion::ClipRef> out;
      const size_t n = static_cast<size_t>(from.size());
      const size_t k = std::min<size_t>(n, static_cast<size_t>(cfg.eval().clips_per_set()));
      for (size_t i = 0; i < k; ++i)
        out.push_back(m.all[from[static_cast<int>(i * n / std::max<size_t>(k, 1))]]);
      return out;
    };
    const bool stage2 = m.settings.init_from_base;
    generalist_clips =
        sample_clips(stage2 ? first_table.consolidation_clips() : first_table.acquisition_clips());
    specialist_clips =
        stage2 ? sample_clips(first_table.acquisition_clips()) : std::vector<motion::ClipRef>{};
  }

  StatusOr<EvalPoint> Evaluate(const std::vector<motion::ClipRef>& clips) const {
    EvalPoint p;
    if (clips.empty()) return p;
    eval::EvalOptions eo = eval::EvalOptions::FromConfig(cfg);
    eo.seeds = {cfg.seed()};
    RGMT_ASSIGN_OR_RETURN(std::vector<eval::RolloutResult> rs,
                          eval::EvaluateClips(m.learner->policy(), m.library, clips, eo));
    std::vector<metrics::RolloutMetrics> mm;
    for (const eval::RolloutResult& r : rs) mm.push_back(r.metrics);
    const metrics::Summary sum = metrics::Summarize(mm);
    p.success = sum.success_rate / 100.0;
    p.mpjpe = sum.mpjpe_mm;
    return p;
  }

  Status WriteCheckpoint() {
    const UpdateEngine& learner = *m.learner;
    const nn::WeightsFile ckpt = learner.Checkpoint();
    Status s = nn::WriteWeightsFile(CheckpointPath(dir, learner.version()), ckpt);
    if (s.ok()) s = nn::WriteWeightsFile(LatestCheckpointPath(dir), ckpt);
    if (!s.ok()) {
      return Status(s.code(), "the checkpoint of update " + std::to_string(learner.version()) +
                                  " was not written (" +
                                  (last_checkpoint >= 0 ? "latest.rgmtw is still update " +
                                                              std::to_string(last_checkpoint)
                                                        : std::string("there is no earlier one")) +
                                  "): " + s.message());
    }
    last_checkpoint = learner.version();
    return OkStatus();
  }

  // A write that failed (a full disk): the run is told to stop, so the actors and the
  // coordinator end cleanly; the error names what was kept.
  Status StopOn(Status s) {
    if (s.ok()) return s;
    RGMT_LOG(ERROR) << "learner: " << s.message() << "; ending the run";
    (void)m.PublishControl(wire::RunControl::STOP);
    (void)m.control_out->raw().Flush(Seconds(2));
    return s;
  }

  // --ingest-only: one batch's worth of chunks, counted, then STOP.
  Status IngestOnly() {
    std::vector<wire::TrajectoryChunk> batch;
    const double t0 = protocol::SteadySeconds();
    (void)m.GatherBatch(&batch, true);
    m.ingest.seconds = protocol::SteadySeconds() - t0;
    RGMT_RETURN_IF_ERROR(m.PublishControl(wire::RunControl::STOP));
    (void)m.control_out->raw().Flush(Seconds(2));
    return m.logger->Close();
  }

  // 3. The batch into the storage, in actor order; the state after each env's last step into
  // *last_critic.
  BatchSummary IntoStorage(const std::vector<wire::TrajectoryChunk>& batch,
                           Eigen::MatrixXf* last_critic) {
    BatchSummary b;
    for (const wire::TrajectoryChunk& c : batch) b.envs += c.num_envs();
    UpdateEngine& learner = *m.learner;
    learner.SetNumEnvs(b.envs);
    RolloutStorage& storage = learner.storage();
    storage.Clear();
    last_critic->resize(m.critic_dim, b.envs);
    int offset = 0;
    for (const wire::TrajectoryChunk& c : batch) {
      AddChunk(c, offset, &storage, &b);
      last_critic->middleCols(offset, c.num_envs()) =
          FloatMatrix(c.last_critic_obs(), c.critic_dim(), c.num_envs());
      for (const wire::EpisodeSummary& e : c.episodes()) {
        if (e.role() != 0) continue;
        b.ep_len += e.length();
        b.ep_ret += e.return_sum();
        b.succ += e.timed_out() ? 1 : 0;
        b.ended += 1;
      }
      env::AddTermsByName(c.term_names(), c.term_sum(), b.terms.data());
      b.term_count += c.term_count();
      offset += c.num_envs();
    }
    return b;
  }

  static void AddChunk(const wire::TrajectoryChunk& c, int offset, RolloutStorage* storage,
                       BatchSummary* b) {
    const int n = c.num_envs(), T = c.horizon();
    const auto obs = FloatMatrix(c.actor_obs(), c.obs_dim(), n * T);
    const auto cobs = FloatMatrix(c.critic_obs(), c.critic_dim(), n * T);
    const auto act = FloatMatrix(c.actions(), c.action_dim(), n * T);
    const auto mean = FloatMatrix(c.mean(), c.action_dim(), n * T);
    const auto stdv = FloatMatrix(c.std(), c.action_dim(), n * T);
    const auto logp = FloatVector(c.log_prob(), n * T);
    const auto rew = FloatVector(c.reward(), n * T);
    const std::vector<int64_t> versions(static_cast<size_t>(n), c.policy_version());
    const Eigen::VectorXf zeros = Eigen::VectorXf::Zero(n);
    for (int t = 0; t < T; ++t) {
      const Eigen::Index c0 = static_cast<Eigen::Index>(t) * n;
      const size_t o = static_cast<size_t>(c0);
      StepBatch step{obs.middleCols(c0, n),
                     cobs.middleCols(c0, n),
                     act.middleCols(c0, n),
                     mean.middleCols(c0, n),
                     stdv.middleCols(c0, n),
                     logp.segment(c0, n),
                     zeros,
                     rew.segment(c0, n),
                     Bytes(c.failure(), o, n),
                     Bytes(c.timeout(), o, n),
                     Bytes(c.diverged(), o, n),
                     Bytes(c.role(), o, n),
                     Ints(c.clip(), o, n),
                     Ints(c.bin(), o, n),
                     versions};
      storage->AddEnvs(t, offset, step);
      for (int e = 0; e < n; ++e) {
        if (static_cast<uint8_t>(c.role()[o + e]) == static_cast<uint8_t>(Role::kAcquisition)) {
          b->acq_reward += rew[c0 + e];
          ++b->acq_steps;
        }
      }
    }
  }

  // STAR's table: the one the chunks' starts were drawn from (uniform if it is gone).
  std::vector<double> TableOf(const std::vector<wire::TrajectoryChunk>& batch) const {
    const wire::SamplingTable* table = &m.latest_table;
    if (auto it = m.tables.find(batch.front().sampling_version()); it != m.tables.end())
      table = &it->second;
    std::vector<double> probs(table->probabilities().begin(), table->probabilities().end());
    if (static_cast<int>(probs.size()) != num_bins) probs.assign(num_bins, 1.0 / num_bins);
    return probs;
  }

  // 4. After the update: metrics.csv / TensorBoard (with the in-run evaluation when due),
  // run.db's row and the progress line.
  Status Record(const UpdateStats& st, const BatchSummary& b, const UpdateTiming& timing,
                size_t actors) {
    const double nan = std::nan("");
    const double mean_len = b.ended ? b.ep_len / b.ended : nan,
                 mean_ret = b.ended ? b.ep_ret / b.ended : nan;
    const double success = b.ended ? b.succ / b.ended : nan;
    EvalPoint gen, spec;
    const int every = cfg.eval().every_updates();
    if (every > 0 && st.update % every == 0) {
      RGMT_ASSIGN_OR_RETURN(gen, Evaluate(generalist_clips));
      RGMT_ASSIGN_OR_RETURN(spec, Evaluate(specialist_clips));
    }
    RGMT_RETURN_IF_ERROR(LogMetrics(st, b, timing, actors, gen, spec));
    store::IterationRow row;
    row.iteration = st.update;
    row.wall_time = protocol::UnixTime();
    row.samples = timing.samples;
    row.samples_per_s = timing.samples_per_s();
    row.policy_loss = st.policy_loss;
    row.value_loss = st.value_loss;
    row.entropy = st.entropy;
    row.kl = st.kl;
    row.lr = st.mean_learning_rate;
    row.clip_fraction = st.clip_fraction;
    row.explained_variance = st.explained_variance;
    if (b.ended) {
      row.mean_episode_length = mean_len;
      row.mean_return = mean_ret;
      row.success_rate = success;
    }
    row.rho = st.rho;
    row.rho_bar = st.rho_bar;
    row.lambda_con = st.lambda_con;
    row.l_con = st.l_con;
    row.acquisition_samples = st.acquisition_samples;
    row.consolidation_samples = st.consolidation_samples;
    if (!std::isnan(gen.success)) {
      row.generalist_success = gen.success;
      row.generalist_mpjpe = gen.mpjpe;
    }
    if (!std::isnan(spec.success)) {
      row.specialist_success = spec.success;
      row.specialist_mpjpe = spec.mpjpe;
    }
    if (Status w = m.db->UpsertIteration(row); !w.ok()) {
      return StopOn(Status(w.code(), "run.db: update " + std::to_string(st.update) +
                                         " not recorded: " + w.message()));
    }
    if (m.options.progress) {
      m.options.progress(
          "update " + std::to_string(st.update) + "/" + std::to_string(m.target) + " | " +
          Fmt("%.0f", timing.samples_per_s()) + " samples/s | ep_len " + Fmt("%.1f", mean_len) +
          " | return " + Fmt("%.3f", mean_ret) + " | clip_end " + Fmt("%.2f", success) +
          " | rho_bar " + Fmt("%.3f", st.rho_bar) + " | lambda " + Fmt("%.2f", st.lambda_con) +
          " | kl " + Fmt("%.4f", st.kl) + " | lr " + Fmt("%.1e", st.mean_learning_rate) +
          " | std " + Fmt("%.3f", st.action_std) + " | actors " + std::to_string(actors));
    }
    return OkStatus();
  }

  Status LogMetrics(const UpdateStats& st, const BatchSummary& b, const UpdateTiming& timing,
                    size_t actors, const EvalPoint& gen, const EvalPoint& spec) {
    const double nan = std::nan("");
    metrics_log::MetricsLogger& log = *m.logger;
    log.Log("episode/length", b.ended ? b.ep_len / b.ended : nan);
    log.Log("episode/return", b.ended ? b.ep_ret / b.ended : nan);
    log.Log("episode/success_rate", b.ended ? b.succ / b.ended : nan);
    log.Log("episode/count", b.ended);
    log.Log("train/reward_per_step", b.acq_steps ? b.acq_reward / b.acq_steps : nan);
    for (const env::RewardTermSpec& t : env::RewardTerms()) {
      log.Log(std::string("reward/") + t.name, b.term_count ? b.terms[t.term] / b.term_count : nan);
    }
    log.Log("loss/policy", st.policy_loss);
    log.Log("loss/value", st.value_loss);
    log.Log("loss/entropy", st.entropy);
    log.Log("loss/l_con", st.l_con);
    log.Log("ppo/kl", st.kl);
    log.Log("ppo/learning_rate", st.learning_rate);
    log.Log("ppo/mean_learning_rate", st.mean_learning_rate);
    log.Log("ppo/clip_fraction", st.clip_fraction);
    log.Log("ppo/explained_variance", st.explained_variance);
    log.Log("ppo/grad_norm", st.grad_norm);
    log.Log("ppo/action_std", st.action_std);
    log.Log("pace/rho", st.rho);
    log.Log("pace/rho_bar", st.rho_bar);
    log.Log("pace/lambda_con", st.lambda_con);
    log.Log("samples/acquisition", static_cast<double>(st.acquisition_samples));
    log.Log("samples/consolidation", static_cast<double>(st.consolidation_samples));
    log.Log("samples/valid_acquisition", static_cast<double>(st.valid_acquisition));
    log.Log("samples/valid_consolidation", static_cast<double>(st.valid_consolidation));
    log.Log("star/pool", static_cast<double>(st.star_pool));
    log.Log("perf/samples_per_s", timing.samples_per_s());
    log.Log("perf/wait_s", timing.wait_s);
    log.Log("perf/update_s", timing.update_s);
    log.Log("perf/forward_backward_s", st.seconds_forward_backward);
    log.Log("perf/gather_s", st.seconds_gather);
    log.Log("perf/optimizer_s", st.seconds_optimizer);
    log.Log("perf/prepare_s", st.seconds_prepare);
    log.Log("runtime/actors", static_cast<double>(actors));
    log.Log("runtime/stale_chunks", static_cast<double>(m.stale_chunks));
    log.Log("runtime/refused_chunks", static_cast<double>(m.chunks_in->refusals().total()));
    log.Log("eval/generalist_success", gen.success);
    log.Log("eval/generalist_mpjpe_mm", gen.mpjpe);
    log.Log("eval/specialist_success", spec.success);
    log.Log("eval/specialist_mpjpe_mm", spec.mpjpe);
    return log.Commit(st.update);
  }

  // 5. The last checkpoint and STOP.
  Status Finish() {
    RGMT_RETURN_IF_ERROR(StopOn(WriteCheckpoint()));
    RGMT_RETURN_IF_ERROR(m.PublishControl(wire::RunControl::STOP));
    (void)m.control_out->raw().Flush(Seconds(2));
    RGMT_LOG(INFO) << "learner: stopped at update " << m.learner->version();
    return m.logger->Close();
  }
};

Status LearnerService::Run() {
  Impl& m = *impl_;
  Phases p(m);
  RGMT_ASSIGN_OR_RETURN(const bool started, p.WaitForFirstTable());
  if (!started) return OkStatus();
  RGMT_RETURN_IF_ERROR(p.BuildLearner());
  UpdateEngine& learner = *m.learner;
  RGMT_LOG(INFO) << "learner: " << config::Variant_Name(p.cfg.variant()) << ", "
                 << learner.policy().num_params() << " actor parameters, " << p.num_bins
                 << " acquisition bins, updates " << learner.version() << " -> " << m.target << ", "
                 << (p.cfg.runtime().sync() ? "sync" : "async");
  RGMT_RETURN_IF_ERROR(m.PublishWeights());
  if (m.options.ingest_only) return p.IngestOnly();

  std::vector<wire::TrajectoryChunk> batch;
  Eigen::MatrixXf last_critic;
  bool first = true;
  auto last_done = std::chrono::steady_clock::now();
  while (learner.version() < m.target) {
    const StatusOr<bool> gathered = m.GatherBatch(&batch, first);
    if (!gathered.ok()) {
      // No progress: keep what was learned, then end the run (exit 4, not restarted).
      (void)p.WriteCheckpoint();
      return p.StopOn(gathered.status());
    }
    if (!*gathered) break;
    first = false;
    const auto t1 = std::chrono::steady_clock::now();
    const BatchSummary b = p.IntoStorage(batch, &last_critic);
    const std::vector<double> probs = p.TableOf(batch);
    if (p.ranks != nullptr) p.ranks->SendUpdate(learner, last_critic, probs);
    const UpdateStats st = learner.Update(last_critic, probs);
    RGMT_RETURN_IF_ERROR(m.PublishWeights());
    const auto t2 = std::chrono::steady_clock::now();
    UpdateTiming timing;
    timing.wait_s = std::chrono::duration<double>(t1 - last_done).count();
    timing.update_s = std::chrono::duration<double>(t2 - t1).count();
    timing.samples = static_cast<int64_t>(b.envs) * p.cfg.ppo().horizon();
    last_done = t2;
    RGMT_RETURN_IF_ERROR(p.Record(st, b, timing, batch.size()));
    if (st.update % p.cfg.runtime().checkpoint_every() == 0)
      RGMT_RETURN_IF_ERROR(p.StopOn(p.WriteCheckpoint()));
  }
  return p.Finish();
}

}  // namespace rgmt::learner
