// Typed protobuf ends of a bus topic: TypedPublisher<Msg> serializes, TypedSubscriber<Msg>
// parses. A message that does not parse is refused and counted (Subscriber::counters()
// .rejected), never a crash.
//   RGMT_ASSIGN_OR_RETURN(auto pub, TypedPublisher<proto::PolicyWeights>::Create(
//                                       bus, "weights", QosKind::kLatestState));
//   RGMT_RETURN_IF_ERROR(pub->Publish(weights, Duration(1.0)));
#ifndef RGMT_COMMON_BUS_TYPED_H_
#define RGMT_COMMON_BUS_TYPED_H_

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/bus/bus.h"
#include "common/util/log.h"
#include "common/util/status.h"

namespace rgmt::bus {

template <typename Msg>
class TypedPublisher {
 public:
  explicit TypedPublisher(std::unique_ptr<Publisher> publisher)
      : publisher_(std::move(publisher)) {}
  TypedPublisher(const TypedPublisher&) = delete;
  TypedPublisher& operator=(const TypedPublisher&) = delete;

  // A publisher of `topic` on `bus`; errors as Bus::CreatePublisher.
  static StatusOr<std::unique_ptr<TypedPublisher>> Create(Bus& bus, const std::string& topic,
                                                          QosKind qos) {
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<Publisher> p, bus.CreatePublisher(topic, qos));
    return std::make_unique<TypedPublisher>(std::move(p));
  }

  // Publishes `msg` (which must not change during the call); errors as
  // Publisher::PublishMessage: kInvalidArgument if a required field is missing.
  // Thread-safe.
  Status Publish(const Msg& msg, Duration timeout) {
    return publisher_->PublishMessage(msg, timeout);
  }

  Publisher& raw() { return *publisher_; }
  int NumMatched() const { return publisher_->NumMatched(); }
  PublisherCounters counters() const { return publisher_->counters(); }

 private:
  std::unique_ptr<Publisher> publisher_;
};

template <typename Msg>
class TypedSubscriber {
 public:
  explicit TypedSubscriber(std::unique_ptr<Subscriber> subscriber)
      : subscriber_(std::move(subscriber)) {}
  TypedSubscriber(const TypedSubscriber&) = delete;
  TypedSubscriber& operator=(const TypedSubscriber&) = delete;

  // A subscriber of `topic` on `bus`; errors as Bus::CreateSubscriber.
  static StatusOr<std::unique_ptr<TypedSubscriber>> Create(Bus& bus, const std::string& topic,
                                                           QosKind qos, int queue_capacity) {
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<Subscriber> s,
                          bus.CreateSubscriber(topic, qos, queue_capacity));
    return std::make_unique<TypedSubscriber>(std::move(s));
  }

  // The oldest queued message that parses, waiting up to `timeout`; nullopt if none came.
  // Messages that do not parse are skipped and counted as rejected.
  std::optional<Msg> Take(Duration timeout) {
    Msg msg;
    if (!Take(timeout, &msg)) return std::nullopt;
    return msg;
  }

  // As Take, parsed into `*msg` (false if none came; `*msg` is then unspecified). Reusing one
  // `*msg` (and so its repeated fields' and strings' capacity) and this subscriber's receive
  // buffer saves the allocations of MB-sized messages. Concurrent calls are serialized.
  bool Take(Duration timeout, Msg* msg) {
    const Clock::time_point deadline =
        timeout.count() > 1e9 ? Clock::time_point::max()
                              : Clock::now() + std::chrono::duration_cast<Clock::duration>(timeout);
    std::lock_guard<std::mutex> lock(mu_);
    for (;;) {
      const Duration left = std::chrono::duration<double>(deadline - Clock::now());
      if (!subscriber_->TakeInto(left.count() > 0 ? left : Duration(0), &buffer_)) return false;
      if (Parse(buffer_, msg)) return true;
    }
  }

  // Every queued message that parses, oldest first, without waiting.
  std::vector<Msg> TakeAll() {
    std::vector<Msg> out;
    for (const std::string& bytes : subscriber_->TakeAll()) {
      Msg msg;
      if (Parse(bytes, &msg)) out.push_back(std::move(msg));
    }
    return out;
  }

  Subscriber& raw() { return *subscriber_; }
  int NumMatched() const { return subscriber_->NumMatched(); }
  SubscriberCounters counters() const { return subscriber_->counters(); }

 private:
  bool Parse(const std::string& bytes, Msg* msg) {
    if (msg->ParseFromString(bytes)) return true;
    subscriber_->CountRejected();
    const uint64_t rejected = subscriber_->counters().rejected;
    if (rejected > 10 && rejected % 1000 != 0) return false;  // keep a flood out of the log
    RGMT_LOG(WARNING) << "bus topic '" << subscriber_->topic() << "': refused a message of "
                      << bytes.size() << " bytes that does not parse as " << msg->GetTypeName()
                      << " (" << rejected << " refused so far)";
    return false;
  }

  std::unique_ptr<Subscriber> subscriber_;
  std::mutex mu_;       // guards buffer_
  std::string buffer_;  // the last message's bytes, recycled by TakeInto
};

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_TYPED_H_
