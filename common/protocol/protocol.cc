#include "common/protocol/protocol.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "common/motion/library.h"

namespace rgmt::protocol {
namespace {

std::string N(int64_t v) { return std::to_string(v); }

// `field` must hold `count` values of `width` bytes.
Status CheckBytes(const std::string& field_name, const std::string& bytes, int64_t count,
                  int width) {
  const int64_t want = count * width;
  if (static_cast<int64_t>(bytes.size()) != want) {
    return InvalidArgumentError(field_name + " has " + N(static_cast<int64_t>(bytes.size())) +
                                " bytes, its dims say " + N(want));
  }
  return OkStatus();
}

Status CheckFlags(const std::string& field_name, const std::string& bytes, int max_value) {
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (static_cast<uint8_t>(bytes[i]) > max_value) {
      return InvalidArgumentError(field_name + "[" + N(static_cast<int64_t>(i)) + "] (" +
                                  N(static_cast<uint8_t>(bytes[i])) +
                                  ") must be <= " + N(max_value));
    }
  }
  return OkStatus();
}

Status CheckEpisodes(const google::protobuf::RepeatedPtrField<wire::EpisodeSummary>& episodes) {
  for (int i = 0; i < episodes.size(); ++i) {
    const wire::EpisodeSummary& e = episodes[i];
    const std::string at = "episodes[" + N(i) + "]";
    if (e.role() != 0 && e.role() != 1)
      return InvalidArgumentError(at + ".role (" + N(e.role()) + ") must be 0 or 1");
    if (e.clip() < 0 || e.start_bin() < 0 || e.end_bin() < 0 || e.length() < 0) {
      return InvalidArgumentError(at + ": clip, start_bin, end_bin and length must be >= 0");
    }
    if (!std::isfinite(e.return_sum()))
      return InvalidArgumentError(at + ".return_sum is not finite");
  }
  return OkStatus();
}

}  // namespace

std::string HostName() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof(buf) - 1) != 0) return "unknown";
  return buf;
}

double UnixTime() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string MakeSenderId(const std::string& role) {
  return role + "-" + HostName() + "-" + std::to_string(getpid()) + "-" +
         std::to_string(static_cast<int64_t>(UnixTime() * 1000));
}

std::vector<std::pair<std::string, std::string>> AllTopics() {
  auto row = [](const auto& topic) {
    using Msg = typename std::decay_t<decltype(topic)>::Message;
    return std::pair<std::string, std::string>(topic.name(), Msg().GetTypeName());
  };
  return {row(kWeights),  row(kControl),    row(kSampling), row(kTrajectories),
          row(kEpisodes), row(kHeartbeats), row(kMocap)};
}

void HeaderStamper::Stamp(const std::string& topic, wire::Header* header) {
  uint64_t seq;
  {
    std::lock_guard<std::mutex> lock(mu_);
    seq = ++sequence_[topic];
  }
  header->set_schema_version(kSchemaVersion);
  header->set_run_id(run_id_);
  header->set_sender(sender_);
  header->set_sequence(seq);
  header->set_wall_time(UnixTime());
}

const char* RefusalName(Refusal r) {
  switch (r) {
    case Refusal::kUnparsed:
      return "does not parse";
    case Refusal::kOtherSchema:
      return "other schema version";
    case Refusal::kOtherRun:
      return "other run id";
    case Refusal::kBadContents:
      return "inconsistent contents";
  }
  return "?";
}

Status CheckHeader(const wire::Header& header, bool has_header, const std::string& run_id,
                   Refusal* why) {
  if (!has_header || header.schema_version() != kSchemaVersion) {
    *why = Refusal::kOtherSchema;
    return InvalidArgumentError(has_header ? "schema version " + N(header.schema_version()) +
                                                 ", this build speaks " + N(kSchemaVersion)
                                           : "no header");
  }
  if (header.run_id() != run_id) {
    *why = Refusal::kOtherRun;
    return InvalidArgumentError("run id '" + header.run_id() + "', this run is '" + run_id + "'");
  }
  return OkStatus();
}

Status CheckChunk(const wire::TrajectoryChunk& c) {
  const int64_t E = c.num_envs(), T = c.horizon();
  if (E < 1 || T < 1 || c.obs_dim() < 1 || c.critic_dim() < 1 || c.action_dim() < 1) {
    return InvalidArgumentError("num_envs (" + N(E) + "), horizon (" + N(T) + "), obs_dim (" +
                                N(c.obs_dim()) + "), critic_dim (" + N(c.critic_dim()) +
                                ") and action_dim (" + N(c.action_dim()) + ") must be >= 1");
  }
  if (c.actor_id() < 0 || c.env_offset() < 0 || c.policy_version() < 0) {
    return InvalidArgumentError("actor_id, env_offset and policy_version must be >= 0");
  }
  const int64_t n = E * T;
  RGMT_RETURN_IF_ERROR(CheckBytes("actor_obs", c.actor_obs(), c.obs_dim() * n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("critic_obs", c.critic_obs(), c.critic_dim() * n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("actions", c.actions(), c.action_dim() * n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("mean", c.mean(), c.action_dim() * n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("std", c.std(), c.action_dim() * n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("log_prob", c.log_prob(), n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("reward", c.reward(), n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("failure", c.failure(), n, 1));
  RGMT_RETURN_IF_ERROR(CheckBytes("timeout", c.timeout(), n, 1));
  RGMT_RETURN_IF_ERROR(CheckBytes("diverged", c.diverged(), n, 1));
  RGMT_RETURN_IF_ERROR(CheckBytes("role", c.role(), n, 1));
  RGMT_RETURN_IF_ERROR(CheckBytes("clip", c.clip(), n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("bin", c.bin(), n, 4));
  RGMT_RETURN_IF_ERROR(CheckBytes("last_critic_obs", c.last_critic_obs(), c.critic_dim() * E, 4));
  RGMT_RETURN_IF_ERROR(CheckFlags("failure", c.failure(), 1));
  RGMT_RETURN_IF_ERROR(CheckFlags("timeout", c.timeout(), 1));
  RGMT_RETURN_IF_ERROR(CheckFlags("diverged", c.diverged(), 1));
  RGMT_RETURN_IF_ERROR(CheckFlags("role", c.role(), 1));
  for (const std::string* f : {&c.clip(), &c.bin()}) {
    for (size_t i = 0; i < f->size(); i += 4) {
      int32_t v;
      std::memcpy(&v, f->data() + i, 4);
      if (v < 0)
        return InvalidArgumentError(std::string(f == &c.clip() ? "clip" : "bin") +
                                    " holds a negative index");
    }
  }
  // Rewards feed every gradient: one NaN would poison the whole batch.
  for (size_t i = 0; i < c.reward().size(); i += 4) {
    float v;
    std::memcpy(&v, c.reward().data() + i, 4);
    if (!std::isfinite(v))
      return InvalidArgumentError("reward[" + N(static_cast<int64_t>(i / 4)) + "] is not finite");
  }
  if (c.term_names_size() != c.term_sum_size()) {
    return InvalidArgumentError("term_sum has " + N(c.term_sum_size()) + " values for " +
                                N(c.term_names_size()) + " term_names");
  }
  for (int i = 0; i < c.term_names_size(); ++i) {
    if (c.term_names(i).empty()) return InvalidArgumentError("term_names[" + N(i) + "] is empty");
  }
  return CheckEpisodes(c.episodes());
}

Status CheckWeights(const wire::PolicyWeights& w, int expected_params) {
  if (w.version() < 0) return InvalidArgumentError("version (" + N(w.version()) + ") must be >= 0");
  if (w.num_params() != expected_params) {
    return InvalidArgumentError("num_params (" + N(w.num_params()) + ") is not this network's " +
                                N(expected_params) + " (another policy config?)");
  }
  RGMT_RETURN_IF_ERROR(CheckBytes("params", w.params(), w.num_params(), 4));
  for (size_t i = 0; i < w.params().size(); i += 4) {
    float v;
    std::memcpy(&v, w.params().data() + i, 4);
    if (!std::isfinite(v))
      return InvalidArgumentError("params[" + N(static_cast<int64_t>(i / 4)) + "] is not finite");
  }
  return OkStatus();
}

Status CheckSamplingTable(const wire::SamplingTable& t, int library_clips, uint32_t library_crc) {
  if (t.library_clips() != library_clips || (library_crc != 0 && t.library_crc() != library_crc)) {
    return InvalidArgumentError("the table's motion library (" + N(t.library_clips()) +
                                " clips, crc " + N(t.library_crc()) + ") is not this process's (" +
                                N(library_clips) + " clips, crc " + N(library_crc) +
                                "): every process of a run must load the same motions");
  }
  for (int32_t c : t.acquisition_clips()) {
    if (c < 0 || c >= library_clips)
      return InvalidArgumentError("acquisition clip " + N(c) + " is out of range");
  }
  for (int32_t c : t.consolidation_clips()) {
    if (c < 0 || c >= library_clips)
      return InvalidArgumentError("consolidation clip " + N(c) + " is out of range");
  }
  double sum = 0;
  for (double p : t.probabilities()) {
    if (!std::isfinite(p) || p < 0)
      return InvalidArgumentError("a probability is negative or not finite");
    sum += p;
  }
  if (t.probabilities_size() > 0 && std::abs(sum - 1.0) > 1e-6) {
    return InvalidArgumentError("probabilities sum to " + std::to_string(sum) + ", not 1");
  }
  if (t.probabilities_size() > 0 && t.acquisition_clips_size() == 0) {
    return InvalidArgumentError("probabilities without acquisition clips");
  }
  if (t.through_version() < -1) return InvalidArgumentError("through_version must be >= -1");
  return OkStatus();
}

Status CheckEpisodeReport(const wire::EpisodeReport& r) {
  if (r.actor_id() < 0 || r.policy_version() < 0)
    return InvalidArgumentError("actor_id and policy_version must be >= 0");
  return CheckEpisodes(r.episodes());
}

Status CheckHeartbeat(const wire::Heartbeat& h) {
  if (h.actor_id() < 0)
    return InvalidArgumentError("actor_id (" + N(h.actor_id()) + ") must be >= 0");
  if (h.num_envs() < 0 || h.num_acquisition() < 0 || h.num_consolidation() < 0 ||
      h.num_acquisition() + h.num_consolidation() != h.num_envs()) {
    return InvalidArgumentError("env counts do not add up");
  }
  return OkStatus();
}

Status CheckRunControl(const wire::RunControl& c) {
  if (c.learner_version() < 0) return InvalidArgumentError("learner_version must be >= 0");
  return OkStatus();
}

Status CheckMocapFrame(const wire::MocapFrame& f) {
  if (f.root_pos_size() != 3 || f.root_quat_size() != 4 || f.joint_pos_size() != sim::kNumJoints) {
    return InvalidArgumentError("a mocap frame needs 3 + 4 + " + N(sim::kNumJoints) +
                                " values, has " + N(f.root_pos_size()) + " + " +
                                N(f.root_quat_size()) + " + " + N(f.joint_pos_size()));
  }
  if (!std::isfinite(f.timestamp_s())) return InvalidArgumentError("timestamp_s is not finite");
  double norm2 = 0;
  for (const auto* field : {&f.root_pos(), &f.root_quat(), &f.joint_pos()}) {
    for (double v : *field) {
      if (!std::isfinite(v)) return InvalidArgumentError("a pose value is not finite");
    }
  }
  for (double q : f.root_quat()) norm2 += q * q;
  if (!(norm2 > 1e-12)) return InvalidArgumentError("root_quat has norm 0");
  return OkStatus();
}

uint32_t LibraryCrc(const std::vector<motion::ClipRef>& all) {
  std::vector<int32_t> flat;
  for (const motion::ClipRef& c : all)
    flat.insert(flat.end(), {c.motion, c.clip, c.start_frame, c.num_frames});
  return motion::Crc32(
      std::string_view(reinterpret_cast<const char*>(flat.data()), flat.size() * sizeof(int32_t)));
}

void LivenessTracker::Seen(int actor_id, double now) {
  Entry& e = actors_[actor_id];
  e.last = std::max(e.last, now);
  e.alive = true;
}

std::vector<int> LivenessTracker::Update(double now) {
  std::vector<int> lost;
  for (auto& [id, e] : actors_) {
    if (e.alive && now - e.last > timeout_s_) {
      e.alive = false;
      lost.push_back(id);
    }
  }
  return lost;
}

bool LivenessTracker::alive(int actor_id) const {
  auto it = actors_.find(actor_id);
  return it != actors_.end() && it->second.alive;
}

std::vector<int> LivenessTracker::Alive() const {
  std::vector<int> out;
  for (const auto& [id, e] : actors_) {
    if (e.alive) out.push_back(id);
  }
  return out;
}

int LivenessTracker::num_alive() const { return static_cast<int>(Alive().size()); }

double LivenessTracker::Silence(int actor_id, double now) const {
  auto it = actors_.find(actor_id);
  return it == actors_.end() ? std::numeric_limits<double>::infinity() : now - it->second.last;
}

}  // namespace rgmt::protocol
