// The message bus between actors, learner and coordinator (DESIGN.md section 2): named topics
// carrying serialized protobuf bytes, with three QoS kinds. Two implementations share these
// semantics: DdsBus (Fast DDS, between processes) and InMemoryBus (one process, tests).
// Typed protobuf wrappers are in common/bus/typed.h; MakeBus (common/bus/make_bus.h) picks an
// implementation from a RuntimeConfig.
#ifndef RGMT_COMMON_BUS_BUS_H_
#define RGMT_COMMON_BUS_BUS_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/util/status.h"

namespace google::protobuf {
class MessageLite;
}  // namespace google::protobuf

namespace rgmt::bus {

// How a topic delivers. Publishers and subscribers of one topic must use the same kind.
enum class QosKind {
  // Reliable, transient-local, keep-last: a late joiner gets the last message of each writer;
  // the subscriber keeps the last queue_capacity messages (of all writers), and a new message
  // beyond them replaces the oldest unread one (counted as dropped). Publish never blocks.
  // For policy weights, sampling tables, run control.
  kLatestState,
  // Reliable, keep-all with a bounded history: nothing is lost while the subscriber keeps up;
  // when it does not, Publish blocks up to its timeout and then returns kDeadlineExceeded
  // (the message is dropped and counted). Volatile: a late joiner gets only newer messages.
  // For trajectory chunks and episode reports.
  kStream,
  // Best effort, volatile, keep-last: may lose messages, never blocks. For heartbeats.
  kBestEffort,
};

// "latest-state", "stream" or "best-effort".
const char* QosKindName(QosKind kind);

using Clock = std::chrono::steady_clock;
using Duration = std::chrono::duration<double>;  // seconds

// Counters of a Publisher; monotonic over its life.
struct PublisherCounters {
  uint64_t published = 0;  // messages accepted for delivery
  uint64_t timed_out = 0;  // Publish calls that returned kDeadlineExceeded (message dropped)
  uint64_t failed = 0;     // Publish calls refused for another reason (too big, bus error)
};

// Counters of a Subscriber; monotonic over its life.
struct SubscriberCounters {
  uint64_t received = 0;  // messages that reached this subscriber's queue
  uint64_t dropped = 0;   // messages discarded unread (replaced by newer ones, queue full)
  uint64_t rejected = 0;  // messages refused: malformed payload, or did not parse (typed)
};

// Sends messages on one topic. Thread-safe: Publish may be called from several threads.
// A Publisher keeps its bus's transport alive: it may outlive the Bus object.
class Publisher {
 public:
  virtual ~Publisher() = default;
  // Sends `bytes`. kStream waits up to `timeout` for room and then returns kDeadlineExceeded
  // (dropped, counted); other kinds never wait. kInvalidArgument if `bytes` is larger than the
  // bus's max message size; kInternal if the transport failed.
  virtual Status Publish(std::string_view bytes, Duration timeout) = 0;
  // Publishes the serialization of `message` (which must not change meanwhile), as Publish;
  // kInvalidArgument if it does not serialize. DdsBus serializes straight into the DDS
  // payload (one copy of an MB-sized message fewer); the default goes through a string.
  virtual Status PublishMessage(const google::protobuf::MessageLite& message, Duration timeout);
  // Waits up to `timeout` until every matched subscriber has acknowledged every message
  // published so far (call before exiting so the last messages are not lost);
  // kDeadlineExceeded if they did not. The in-memory bus delivers at once: always ok.
  virtual Status Flush(Duration timeout) = 0;
  // Number of subscribers currently matched (for start-up waits and tests).
  virtual int NumMatched() const = 0;
  virtual PublisherCounters counters() const = 0;
  // Full topic name ("rgmt/<run_id>/<topic>").
  virtual const std::string& topic() const = 0;
};

// Receives messages of one topic into a bounded queue. Thread-safe.
class Subscriber {
 public:
  virtual ~Subscriber() = default;
  // The oldest queued message, waiting up to `timeout` for one; nullopt if none came.
  virtual std::optional<std::string> Take(Duration timeout) = 0;
  // As Take, into `*out` (false, `*out` untouched, if none came). The old contents of `*out`
  // may be recycled as the buffer of a later message: with MB-sized messages, pass the same
  // string each time to save a fresh allocation (and its page faults) per message.
  virtual bool TakeInto(Duration timeout, std::string* out) {
    std::optional<std::string> m = Take(timeout);
    if (!m) return false;
    *out = std::move(*m);
    return true;
  }
  // Every queued message, oldest first, without waiting (may be empty).
  virtual std::vector<std::string> TakeAll() = 0;
  // Number of publishers currently matched.
  virtual int NumMatched() const = 0;
  virtual SubscriberCounters counters() const = 0;
  // Counts one message refused above the bus (e.g. it did not parse); see TypedSubscriber.
  virtual void CountRejected() = 0;
  virtual const std::string& topic() const = 0;
};

// A bus: a factory of publishers and subscribers on named topics of one run.
// Thread-safe. Topic names are short relative names ("weights", "trajectories"); the bus
// scopes them to its run id, so two runs on one bus domain never see each other's messages.
class Bus {
 public:
  virtual ~Bus() = default;
  // kInvalidArgument for a bad topic name; kInternal if the transport refused the endpoint.
  virtual StatusOr<std::unique_ptr<Publisher>> CreatePublisher(const std::string& topic,
                                                               QosKind qos) = 0;
  // `queue_capacity` (>= 1) bounds the messages held for Take. kStream: when the queue is full
  // the bus stops accepting (back-pressure on publishers); other kinds drop the oldest.
  virtual StatusOr<std::unique_ptr<Subscriber>> CreateSubscriber(const std::string& topic,
                                                                 QosKind qos,
                                                                 int queue_capacity) = 0;
  // Largest message (bytes) a publisher accepts.
  virtual size_t max_message_bytes() const = 0;
  const std::string& run_id() const { return run_id_; }

 protected:
  explicit Bus(std::string run_id) : run_id_(std::move(run_id)) {}

 private:
  std::string run_id_;
};

// Ok if `name` is a valid run id: 1..100 characters of [A-Za-z0-9_.-].
Status ValidateRunId(const std::string& name);
// Ok if `name` is a valid topic: 1..128 characters of [A-Za-z0-9_.-/], no leading, trailing
// or doubled '/'.
Status ValidateTopicName(const std::string& name);
// "rgmt/<run_id>/<topic>": the name a topic has on the wire.
std::string FullTopicName(const std::string& run_id, const std::string& topic);

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_BUS_H_
