#include "common/bus/in_memory_bus.h"

#include <google/protobuf/message_lite.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

namespace rgmt::bus {

namespace inmem {

// One subscriber's queue; guarded by its topic's mutex.
struct SubQueue {
  std::deque<std::string> messages;
  size_t capacity = 1;
  SubscriberCounters counters;
};

// A topic of a domain; every field is guarded by `mu`.
struct Topic {
  std::string name;
  QosKind qos = QosKind::kStream;
  std::mutex mu;
  std::condition_variable cv;       // a message arrived, or room was made
  std::optional<std::string> last;  // latest-state: kept while a publisher lives
  int publishers = 0;
  std::list<SubQueue*> subscribers;
};

// Appends `message`, dropping the oldest when `sub` is full.
inline void PushDropOldest(SubQueue* sub, std::string message) {
  if (sub->messages.size() >= sub->capacity) {
    sub->messages.pop_front();
    ++sub->counters.dropped;
  }
  sub->messages.push_back(std::move(message));
  ++sub->counters.received;
}

inline Clock::time_point DeadlineAfter(Duration timeout) {
  if (timeout.count() > 1e9) return Clock::time_point::max();
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(timeout.count() > 0 ? timeout : Duration(0));
}

}  // namespace inmem

using inmem::DeadlineAfter;
using inmem::PushDropOldest;
using inmem::SubQueue;
using inmem::Topic;

class InMemoryDomain {
 public:
  // The live topic `name`, created if needed; kFailedPrecondition if it lives with another QoS.
  StatusOr<std::shared_ptr<Topic>> GetTopic(const std::string& name, QosKind qos) {
    std::lock_guard<std::mutex> lock(mu_);
    std::shared_ptr<Topic> topic = topics_[name].lock();
    if (topic) {
      if (topic->qos != qos) {
        return FailedPreconditionError("bus topic '" + name + "' is " + QosKindName(topic->qos) +
                                       ", asked for " + QosKindName(qos));
      }
      return topic;
    }
    topic = std::make_shared<Topic>();
    topic->name = name;
    topic->qos = qos;
    topics_[name] = topic;
    // forget dead topics so the map does not grow without bound
    for (auto it = topics_.begin(); it != topics_.end();) {
      it = it->second.expired() ? topics_.erase(it) : std::next(it);
    }
    return topic;
  }

 private:
  std::mutex mu_;
  std::map<std::string, std::weak_ptr<Topic>> topics_;
};

namespace {

class InMemoryPublisher final : public Publisher {
 public:
  InMemoryPublisher(std::shared_ptr<Topic> topic, size_t max_bytes)
      : topic_(std::move(topic)), max_bytes_(max_bytes) {
    std::lock_guard<std::mutex> lock(topic_->mu);
    ++topic_->publishers;
  }
  ~InMemoryPublisher() override {
    std::lock_guard<std::mutex> lock(topic_->mu);
    if (--topic_->publishers == 0) topic_->last.reset();
  }

  Status Publish(std::string_view bytes, Duration timeout) override {
    if (bytes.size() > max_bytes_) {
      ++failed_;
      return InvalidArgumentError("bus topic '" + topic_->name + "': message of " +
                                  std::to_string(bytes.size()) + " bytes is over the bus's " +
                                  std::to_string(max_bytes_) + "-byte limit");
    }
    std::unique_lock<std::mutex> lock(topic_->mu);
    if (topic_->qos == QosKind::kStream) {
      const auto has_room = [this] {
        for (const SubQueue* sub : topic_->subscribers) {
          if (sub->messages.size() >= sub->capacity) return false;
        }
        return true;
      };
      if (!topic_->cv.wait_until(lock, DeadlineAfter(timeout), has_room)) {
        const uint64_t n = ++timed_out_;
        return DeadlineExceededError("bus topic '" + topic_->name + "': no room after " +
                                     std::to_string(timeout.count()) +
                                     " s (a subscriber is not keeping up); message dropped (" +
                                     std::to_string(n) + " so far)");
      }
      Deliver(bytes, /*drop_oldest=*/false);
    } else {
      if (topic_->qos == QosKind::kLatestState) topic_->last = std::string(bytes);
      Deliver(bytes, /*drop_oldest=*/true);
    }
    ++published_;
    lock.unlock();
    topic_->cv.notify_all();
    return OkStatus();
  }

  Status PublishMessage(const google::protobuf::MessageLite& message, Duration timeout) override {
    std::string bytes;
    if (!message.SerializeToString(&bytes)) {
      ++failed_;
      return InvalidArgumentError("bus topic '" + topic_->name + "': a " + message.GetTypeName() +
                                  " did not serialize (a required field is missing)");
    }
    return Publish(bytes, timeout);
  }

  Status Flush(Duration) override { return OkStatus(); }

  int NumMatched() const override {
    std::lock_guard<std::mutex> lock(topic_->mu);
    return static_cast<int>(topic_->subscribers.size());
  }
  PublisherCounters counters() const override {
    return {published_.load(), timed_out_.load(), failed_.load()};
  }
  const std::string& topic() const override { return topic_->name; }

 private:
  // Copies `bytes` into every subscriber's queue; the caller holds topic_->mu.
  void Deliver(std::string_view bytes, bool drop_oldest) {
    for (SubQueue* sub : topic_->subscribers) {
      if (drop_oldest) {
        PushDropOldest(sub, std::string(bytes));
      } else {
        sub->messages.emplace_back(bytes);
        ++sub->counters.received;
      }
    }
  }

  std::shared_ptr<Topic> topic_;
  size_t max_bytes_;
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> timed_out_{0};
  std::atomic<uint64_t> failed_{0};
};

class InMemorySubscriber final : public Subscriber {
 public:
  InMemorySubscriber(std::shared_ptr<Topic> topic, size_t capacity) : topic_(std::move(topic)) {
    queue_.capacity = capacity;
    std::lock_guard<std::mutex> lock(topic_->mu);
    if (topic_->qos == QosKind::kLatestState && topic_->last && topic_->publishers > 0) {
      PushDropOldest(&queue_, *topic_->last);  // transient-local: the late joiner's copy
    }
    topic_->subscribers.push_back(&queue_);
  }
  ~InMemorySubscriber() override {
    {
      std::lock_guard<std::mutex> lock(topic_->mu);
      topic_->subscribers.remove(&queue_);
    }
    topic_->cv.notify_all();  // a stream publisher may have waited for our room
  }

  std::optional<std::string> Take(Duration timeout) override {
    std::unique_lock<std::mutex> lock(topic_->mu);
    if (!topic_->cv.wait_until(lock, DeadlineAfter(timeout),
                               [this] { return !queue_.messages.empty(); })) {
      return std::nullopt;
    }
    std::string message = std::move(queue_.messages.front());
    queue_.messages.pop_front();
    lock.unlock();
    topic_->cv.notify_all();
    return message;
  }

  std::vector<std::string> TakeAll() override {
    std::vector<std::string> out;
    {
      std::lock_guard<std::mutex> lock(topic_->mu);
      out.reserve(queue_.messages.size());
      for (std::string& m : queue_.messages) out.push_back(std::move(m));
      queue_.messages.clear();
    }
    topic_->cv.notify_all();
    return out;
  }

  int NumMatched() const override {
    std::lock_guard<std::mutex> lock(topic_->mu);
    return topic_->publishers;
  }
  SubscriberCounters counters() const override {
    std::lock_guard<std::mutex> lock(topic_->mu);
    return queue_.counters;
  }
  void CountRejected() override {
    std::lock_guard<std::mutex> lock(topic_->mu);
    ++queue_.counters.rejected;
  }
  const std::string& topic() const override { return topic_->name; }

 private:
  std::shared_ptr<Topic> topic_;
  SubQueue queue_;
};

}  // namespace

Status InMemoryBusOptions::Validate() const {
  RGMT_RETURN_IF_ERROR(ValidateRunId(run_id));
  if (max_message_bytes < 1) {
    return InvalidArgumentError("in-memory bus max_message_bytes (0) must be >= 1");
  }
  return OkStatus();
}

InMemoryBus::InMemoryBus(InMemoryBusOptions options)
    : Bus(options.run_id), options_(std::move(options)) {}

StatusOr<std::unique_ptr<InMemoryBus>> InMemoryBus::Create(InMemoryBusOptions options) {
  RGMT_RETURN_IF_ERROR(options.Validate());
  if (!options.domain) options.domain = DefaultDomain();
  return std::unique_ptr<InMemoryBus>(new InMemoryBus(std::move(options)));
}

std::shared_ptr<InMemoryDomain> InMemoryBus::NewDomain() {
  return std::make_shared<InMemoryDomain>();
}

std::shared_ptr<InMemoryDomain> InMemoryBus::DefaultDomain() {
  static const std::shared_ptr<InMemoryDomain> domain = NewDomain();
  return domain;
}

StatusOr<std::unique_ptr<Publisher>> InMemoryBus::CreatePublisher(const std::string& topic,
                                                                  QosKind qos) {
  RGMT_RETURN_IF_ERROR(ValidateTopicName(topic));
  RGMT_ASSIGN_OR_RETURN(std::shared_ptr<Topic> t,
                        options_.domain->GetTopic(FullTopicName(run_id(), topic), qos));
  return std::unique_ptr<Publisher>(
      new InMemoryPublisher(std::move(t), options_.max_message_bytes));
}

StatusOr<std::unique_ptr<Subscriber>> InMemoryBus::CreateSubscriber(const std::string& topic,
                                                                    QosKind qos,
                                                                    int queue_capacity) {
  RGMT_RETURN_IF_ERROR(ValidateTopicName(topic));
  if (queue_capacity < 1) {
    return InvalidArgumentError("bus topic '" + topic + "': queue_capacity (" +
                                std::to_string(queue_capacity) + ") must be >= 1");
  }
  RGMT_ASSIGN_OR_RETURN(std::shared_ptr<Topic> t,
                        options_.domain->GetTopic(FullTopicName(run_id(), topic), qos));
  return std::unique_ptr<Subscriber>(
      new InMemorySubscriber(std::move(t), static_cast<size_t>(queue_capacity)));
}

}  // namespace rgmt::bus
