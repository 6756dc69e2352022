// The run's wire protocol over the bus (proto/messages.proto): topic names, headers, the
// checks a receiver makes before it trusts a message, packing of number arrays, and actor
// liveness. Shared by the actor, learner and coordinator processes, which meet only here.
//
//   RGMT_ASSIGN_OR_RETURN(auto in, protocol::Inbox<wire::PolicyWeights>::Create(
//       bus, protocol::kWeights, 1,
//       [&](const wire::PolicyWeights& w) { return protocol::CheckWeights(w, num_params); }));
//   wire::PolicyWeights w;
//   if (in->Take(bus::Duration(0.1), &w)) ...  // only messages that passed every check
#ifndef RGMT_COMMON_PROTOCOL_PROTOCOL_H_
#define RGMT_COMMON_PROTOCOL_PROTOCOL_H_

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "common/bus/topics.h"
#include "common/bus/typed.h"
#include "common/motion/motion_view.h"
#include "common/util/log.h"
#include "common/util/status.h"
#include "proto/messages.pb.h"

namespace rgmt::protocol {

// The schema every process of this build speaks (wire::Header.schema_version).
inline constexpr uint32_t kSchemaVersion = 1;

// A bus topic with its message type: a row of bus::kRunTopics (name, QoS, publishers) bound
// to Msg, so an endpoint cannot meet a topic with another type or another QoS.
template <typename Msg>
struct Topic {
  using Message = Msg;
  const bus::TopicSpec* spec;
  std::string name() const { return std::string(spec->name); }
  bus::QosKind qos() const { return spec->qos; }
};

inline constexpr Topic<wire::PolicyWeights> kWeights{&bus::RunTopic("weights")};
inline constexpr Topic<wire::RunControl> kControl{&bus::RunTopic("control")};
inline constexpr Topic<wire::SamplingTable> kSampling{&bus::RunTopic("sampling")};
inline constexpr Topic<wire::TrajectoryChunk> kTrajectories{&bus::RunTopic("trajectories")};
inline constexpr Topic<wire::EpisodeReport> kEpisodes{&bus::RunTopic("episodes")};
inline constexpr Topic<wire::Heartbeat> kHeartbeats{&bus::RunTopic("heartbeats")};
inline constexpr Topic<wire::MocapFrame> kMocap{&bus::RunTopic("mocap")};

// Every descriptor above: (name, message type name), for the tests that hold them to
// bus::kRunTopics.
std::vector<std::pair<std::string, std::string>> AllTopics();

// A raw typed subscriber of `topic` with its QoS (no checks: tests and tools; a process
// reads through an Inbox).
template <typename Msg>
StatusOr<std::unique_ptr<bus::TypedSubscriber<Msg>>> MakeSubscriber(bus::Bus& bus,
                                                                    const Topic<Msg>& topic,
                                                                    int queue_capacity) {
  return bus::TypedSubscriber<Msg>::Create(bus, topic.name(), topic.qos(), queue_capacity);
}

// A publisher of `topic` with its QoS.
template <typename Msg>
StatusOr<std::unique_ptr<bus::TypedPublisher<Msg>>> MakePublisher(bus::Bus& bus,
                                                                  const Topic<Msg>& topic) {
  return bus::TypedPublisher<Msg>::Create(bus, topic.name(), topic.qos());
}

// "<role>-<host>-<pid>-<start ms>": names one incarnation of a process (a restarted learner
// has another, so actors know its weights are new even at an old version).
std::string MakeSenderId(const std::string& role);
std::string HostName();
double UnixTime();

// Fills headers of one sender: schema version, run id, sender, a per-topic sequence number.
// Thread-safe.
class HeaderStamper {
 public:
  HeaderStamper(std::string run_id, std::string sender)
      : run_id_(std::move(run_id)), sender_(std::move(sender)) {}
  void Stamp(const std::string& topic, wire::Header* header);
  template <typename Msg>
  void Stamp(const Topic<Msg>& topic, wire::Header* header) {
    Stamp(topic.name(), header);
  }
  const std::string& sender() const { return sender_; }
  const std::string& run_id() const { return run_id_; }

 private:
  std::string run_id_, sender_;
  std::mutex mu_;
  std::map<std::string, uint64_t> sequence_;
};

// Why a message was refused.
enum class Refusal {
  kUnparsed,     // bytes that do not parse as the message (counted by the subscriber)
  kOtherSchema,  // header.schema_version != kSchemaVersion (or no header)
  kOtherRun,     // header.run_id != this run's
  kBadContents,  // sizes that do not agree, values out of range
};
const char* RefusalName(Refusal r);

struct RefusalCounts {
  uint64_t unparsed = 0, other_schema = 0, other_run = 0, bad_contents = 0;
  uint64_t total() const { return unparsed + other_schema + other_run + bad_contents; }
};

// The header checks: kInvalidArgument "schema version 7, this build speaks 1" (*why =
// kOtherSchema) or "run id 'x', this run is 'y'" (*why = kOtherRun).
Status CheckHeader(const wire::Header& header, bool has_header, const std::string& run_id,
                   Refusal* why);

// Contents checks (kInvalidArgument naming the field): every array has the size its dims
// say, roles and flags are 0/1, indices in range.
Status CheckChunk(const wire::TrajectoryChunk& chunk);
// num_params == expected_params (the receiver's network), params holds them.
Status CheckWeights(const wire::PolicyWeights& weights, int expected_params);
// Clip indices < library_clips; probabilities finite, >= 0; library matches when given.
Status CheckSamplingTable(const wire::SamplingTable& table, int library_clips,
                          uint32_t library_crc);
Status CheckEpisodeReport(const wire::EpisodeReport& report);
Status CheckHeartbeat(const wire::Heartbeat& heartbeat);
Status CheckRunControl(const wire::RunControl& control);
// 3 + 4 + 29 values, all finite; a root quaternion of norm > 0 and a finite timestamp (a NaN
// would reach the policy and the robot's joint targets).
Status CheckMocapFrame(const wire::MocapFrame& frame);

// CRC-32 of a library's clip list (motion, clip, start, frames of each), its fingerprint.
uint32_t LibraryCrc(const std::vector<motion::ClipRef>& all_clips);

// Packing of number arrays into `bytes` fields (little-endian hosts: x86-64, aarch64).
template <typename T>
void PackArray(const T* data, size_t n, std::string* out) {
  static_assert(std::is_trivially_copyable_v<T>);
  out->resize(n * sizeof(T));
  if (n) std::memcpy(out->data(), data, n * sizeof(T));
}
// Copies `bytes` into `out` (which must hold exactly bytes.size() / sizeof(T) values: the
// caller checked sizes with CheckChunk); false on a size mismatch.
template <typename T>
bool UnpackArray(std::string_view bytes, T* out, size_t n) {
  static_assert(std::is_trivially_copyable_v<T>);
  if (bytes.size() != n * sizeof(T)) return false;
  if (n) std::memcpy(out, bytes.data(), n * sizeof(T));
  return true;
}

// A typed subscriber that hands out only messages that pass the header check and
// `contents_check`; every refusal is counted by reason and logged (rate-limited).
template <typename Msg>
class Inbox {
 public:
  using ContentsCheck = std::function<Status(const Msg&)>;

  static StatusOr<std::unique_ptr<Inbox>> Create(bus::Bus& bus, const Topic<Msg>& topic,
                                                 int queue_capacity,
                                                 ContentsCheck check = nullptr) {
    RGMT_ASSIGN_OR_RETURN(auto sub, bus::TypedSubscriber<Msg>::Create(bus, topic.name(),
                                                                      topic.qos(), queue_capacity));
    return std::unique_ptr<Inbox>(new Inbox(std::move(sub), bus.run_id(), std::move(check)));
  }

  // The oldest queued message that passes every check, waiting up to `timeout`.
  bool Take(bus::Duration timeout, Msg* msg) {
    const bus::Clock::time_point deadline =
        bus::Clock::now() + std::chrono::duration_cast<bus::Clock::duration>(timeout);
    for (;;) {
      const bus::Duration left = std::chrono::duration<double>(deadline - bus::Clock::now());
      if (!sub_->Take(left.count() > 0 ? left : bus::Duration(0), msg)) return false;
      Refusal why = Refusal::kBadContents;
      Status s = CheckHeader(msg->header(), msg->has_header(), run_id_, &why);
      if (s.ok() && check_) s = check_(*msg);
      if (s.ok()) return true;
      Refuse(why, s);
    }
  }
  // The newest message that passes, dropping older queued ones (counted as superseded, not
  // refused); false if none is queued.
  bool TakeLatest(Msg* msg) {
    bool got = false;
    Msg m;
    while (Take(bus::Duration(0), &m)) {
      *msg = std::move(m);
      got = true;
    }
    return got;
  }

  RefusalCounts refusals() const {
    std::lock_guard<std::mutex> lock(mu_);
    RefusalCounts c = counts_;
    c.unparsed = sub_->counters().rejected;
    return c;
  }
  int NumMatched() const { return sub_->NumMatched(); }
  bus::SubscriberCounters counters() const { return sub_->counters(); }

 private:
  Inbox(std::unique_ptr<bus::TypedSubscriber<Msg>> sub, std::string run_id, ContentsCheck check)
      : sub_(std::move(sub)), run_id_(std::move(run_id)), check_(std::move(check)) {}

  void Refuse(Refusal why, const Status& s) {
    uint64_t n;
    {
      std::lock_guard<std::mutex> lock(mu_);
      uint64_t* c = why == Refusal::kOtherSchema ? &counts_.other_schema
                    : why == Refusal::kOtherRun  ? &counts_.other_run
                                                 : &counts_.bad_contents;
      n = ++*c;
    }
    if (n <= 10 || n % 1000 == 0) {
      RGMT_LOG(WARNING) << "bus topic '" << sub_->raw().topic() << "': refused a "
                        << Msg().GetTypeName() << " (" << RefusalName(why) << "): " << s.message()
                        << " [" << n << " so far]";
    }
  }

  std::unique_ptr<bus::TypedSubscriber<Msg>> sub_;
  std::string run_id_;
  ContentsCheck check_;
  mutable std::mutex mu_;
  RefusalCounts counts_;
};

// The control topic has several writers (the learner's RUN after every update; a STOP from
// the learner, an operator or a stray run), so its subscribers queue this many messages and
// read every one: a STOP must not be lost behind a RUN that came after it.
inline constexpr int kControlQueue = 16;

// Takes every queued RunControl that passes the checks: *latest gets the newest; true if any
// of them was a STOP (a STOP is final, whatever follows it). False and *latest untouched
// if none was queued.
inline bool TakeControl(Inbox<wire::RunControl>& inbox, wire::RunControl* latest, bool* stop) {
  bool got = false;
  wire::RunControl c;
  while (inbox.Take(bus::Duration(0), &c)) {
    if (c.command() == wire::RunControl::STOP) *stop = true;
    *latest = std::move(c);
    got = true;
  }
  return got;
}

// Which actors are alive: an actor is alive from any sign of life (heartbeat, chunk,
// report) until `timeout_s` passes without one; then it is lost (reported once by
// TakeNewlyLost). A lost actor that speaks again is alive again. Not thread-safe.
class LivenessTracker {
 public:
  explicit LivenessTracker(double timeout_s) : timeout_s_(timeout_s) {}
  // Records a sign of life of `actor_id` at `now` (steady seconds).
  void Seen(int actor_id, double now);
  // Updates states at `now`; returns actors that became lost since the last call.
  std::vector<int> Update(double now);
  bool alive(int actor_id) const;
  std::vector<int> Alive() const;  // ascending ids
  int num_alive() const;
  // Seconds since the actor's last sign of life (infinity if never seen).
  double Silence(int actor_id, double now) const;

 private:
  struct Entry {
    double last = 0;
    bool alive = true;
  };
  double timeout_s_;
  std::map<int, Entry> actors_;
};

// Steady-clock seconds (for LivenessTracker and timeouts).
double SteadySeconds();

// Whether a peer is gone: its topic has had no matched writer for longer than `limit_s`
// (runtime.timing.peer_lost_s), counted from the last poll that saw one (or from construction).
class PeerWatch {
 public:
  explicit PeerWatch(double limit_s) : limit_s_(limit_s), last_seen_(SteadySeconds()) {}
  // Polls `matched` writers at `now`; true once there were none for longer than the limit.
  bool Lost(int matched, double now) {
    if (matched > 0) last_seen_ = now;
    return now - last_seen_ > limit_s_;
  }
  double since(double now) const { return now - last_seen_; }

 private:
  double limit_s_;
  double last_seen_;
};

// Whether this process went silent for longer than its DDS lease (SIGSTOP, swapping, a
// starved host): polled by a thread that wakes every period, it records a wake that came more
// than `limit_s` (runtime.bus.lease_duration_s) after the one before. Its peers may then have
// dropped this participant, and Fast DDS 2.9.1 does not always match it again (see
// fastdds_workarounds.h). Thread-safe.
class FreezeWatch {
 public:
  explicit FreezeWatch(double limit_s) : limit_s_(limit_s) {}
  // A wake of the polling thread at `now` (steady seconds).
  void Tick(double now) {
    std::lock_guard<std::mutex> lock(mu_);
    if (last_ > 0 && now - last_ > limit_s_) {
      froze_s_ = std::max(froze_s_, now - last_);
      ended_at_ = now;
    }
    last_ = now;
  }
  // The longest silence over the limit since the last clear, or 0.
  double froze_s() const {
    std::lock_guard<std::mutex> lock(mu_);
    return froze_s_;
  }
  // Forgets the silences that ended before `t` (a peer answered what was sent after them).
  void ClearIfEndedBefore(double t) {
    std::lock_guard<std::mutex> lock(mu_);
    if (ended_at_ < t) froze_s_ = 0;
  }

 private:
  const double limit_s_;
  mutable std::mutex mu_;
  double last_ = 0;
  double froze_s_ = 0;
  double ended_at_ = 0;
};

}  // namespace rgmt::protocol

#endif  // RGMT_COMMON_PROTOCOL_PROTOCOL_H_
