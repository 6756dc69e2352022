#include "common/bus/dds_bus.h"

#include <arpa/inet.h>
#include <google/protobuf/message_lite.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/topic/qos/TopicQos.hpp>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "common/bus/bytes_type.h"
#include "common/bus/dds_qos.h"
#include "common/bus/security.h"
#include "common/util/log.h"

namespace rgmt::bus {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

constexpr size_t kMinShmSegment = size_t{1} << 20;
constexpr size_t kMaxShmSegment = size_t{4} << 30;  // Fast DDS keeps it in a uint32

std::string ToString(ReturnCode_t rc) {
  switch (rc()) {
    case ReturnCode_t::RETCODE_OK:
      return "ok";
    case ReturnCode_t::RETCODE_ERROR:
      return "error";
    case ReturnCode_t::RETCODE_UNSUPPORTED:
      return "unsupported";
    case ReturnCode_t::RETCODE_BAD_PARAMETER:
      return "bad parameter";
    case ReturnCode_t::RETCODE_PRECONDITION_NOT_MET:
      return "precondition not met";
    case ReturnCode_t::RETCODE_OUT_OF_RESOURCES:
      return "out of resources";
    case ReturnCode_t::RETCODE_NOT_ENABLED:
      return "not enabled";
    case ReturnCode_t::RETCODE_IMMUTABLE_POLICY:
      return "immutable policy";
    case ReturnCode_t::RETCODE_INCONSISTENT_POLICY:
      return "inconsistent policy";
    case ReturnCode_t::RETCODE_ALREADY_DELETED:
      return "already deleted";
    case ReturnCode_t::RETCODE_TIMEOUT:
      return "timeout";
    case ReturnCode_t::RETCODE_NO_DATA:
      return "no data";
    case ReturnCode_t::RETCODE_ILLEGAL_OPERATION:
      return "illegal operation";
    default:
      return "return code " + std::to_string(rc());
  }
}

Clock::time_point DeadlineAfter(Duration timeout) {
  if (timeout.count() > 1e9) return Clock::time_point::max();
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(timeout.count() > 0 ? timeout : Duration(0));
}

// RGMT_FASTDDS_LOG is set (to warning or info): Fast DDS's own log and the discovery log
// of every participant are on.
bool FastDdsLogRequested() {
  const char* env = std::getenv("RGMT_FASTDDS_LOG");
  return env != nullptr && (std::string_view(env) == "warning" || std::string_view(env) == "info");
}

}  // namespace

// A participant's watch on the others. Secured (a CA subject given): a remote participant
// without an identity token (no certificate) or whose authentication failed (a certificate of
// another CA, a bad handshake) is refused by Fast DDS before any of its data is read; this
// counts and logs it, once per participant. With `log_discovery` (RGMT_FASTDDS_LOG set), every
// remote participant that is discovered, removed or dropped is logged with its locators (the
// shared-memory ports it listens on). Fast DDS calls it from its own threads.
class RefusalListener final : public dds::DomainParticipantListener {
 public:
  RefusalListener(std::string where, std::string ca_subject, bool log_discovery)
      : where_(std::move(where)),
        ca_subject_(std::move(ca_subject)),
        log_discovery_(log_discovery) {}
  // Fast DDS drops both kinds silently on one side (an open participant's security mask does
  // not match; a handshake this side starts with another CA's participant is never answered).
  void on_participant_discovery(dds::DomainParticipant*,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    if (log_discovery_) LogDiscovery(info);
    if (ca_subject_.empty() ||
        info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT)
      return;
    const std::string name = info.info.m_participantName.to_string();
    const rtps::IdentityToken& token = info.info.identity_token_;
    if (token.is_nil()) {
      Refuse(info.info.m_guid, "it has no certificate (an open bus participant)", name);
      return;
    }
    for (const rtps::Property& p : token.properties()) {
      if (p.name() == "dds.ca.sn" && p.value() != ca_subject_) {
        Refuse(info.info.m_guid, ("its certificate is of another CA (" + p.value() + ")").c_str(),
               name);
      }
    }
  }
  void onParticipantAuthentication(dds::DomainParticipant*,
                                   rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status == rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) {
      Refuse(info.guid,
             "its authentication failed (a certificate of another CA, or a bad handshake)", "");
    }
  }
  uint64_t refused() const { return refused_.load(); }

 private:
  void LogDiscovery(const rtps::ParticipantDiscoveryInfo& info) {
    using S = rtps::ParticipantDiscoveryInfo;
    const char* what = info.status == S::DISCOVERED_PARTICIPANT    ? "discovered"
                       : info.status == S::CHANGED_QOS_PARTICIPANT ? nullptr
                       : info.status == S::REMOVED_PARTICIPANT     ? "removed"
                       : info.status == S::DROPPED_PARTICIPANT     ? "dropped (lease expired)"
                                                                   : "ignored";
    if (what == nullptr) return;
    std::ostringstream line;
    line << where_ << ": participant " << info.info.m_guid.guidPrefix << " '"
         << info.info.m_participantName.to_string() << "' " << what << "; metatraffic "
         << info.info.metatraffic_locators << ", user " << info.info.default_locators;
    RGMT_LOG(INFO) << line.str();
  }
  void Refuse(const rtps::GUID_t& guid, const char* why, const std::string& name) {
    std::ostringstream id;
    id << guid.guidPrefix;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!seen_.insert(id.str()).second) return;
    }
    const uint64_t n = refused_.fetch_add(1) + 1;
    RGMT_LOG(WARNING) << where_ << ": refused participant " << id.str()
                      << (name.empty() ? "" : " '" + name + "'") << ": " << why
                      << "; nothing it sends is read (" << n << " refused so far)";
  }
  const std::string where_;
  const std::string ca_subject_;  // empty: not secured
  const bool log_discovery_;
  std::atomic<uint64_t> refused_{0};
  std::mutex mu_;
  std::set<std::string> seen_;
};

// The participant, its one DDS publisher and subscriber, the registered type and the
// topics, each deleted in order when the last bus endpoint lets go.
class DdsBus::Participant {
 public:
  static StatusOr<std::shared_ptr<Participant>> Create(const DdsBusOptions& options) {
    std::shared_ptr<Participant> p(new Participant(options));
    dds::DomainParticipantQos pq;
    RGMT_RETURN_IF_ERROR(MakeParticipantQos(options, &pq));
    auto* factory = dds::DomainParticipantFactory::get_instance();
    DisableIntraprocessDelivery();
    const std::string where = "dds bus (domain " + std::to_string(options.domain_id) + ")";
    if (!options.security_dir.empty()) {
      // Fast DDS says only "initialization error" for a bad file; this names it.
      if (Status s = VerifySecurityRole(options.security_dir, options.security_role); !s.ok()) {
        return s.WithPrefix(where + ": security folder");
      }
      // A folder made for one run grants only that run's topics: refused here, by name,
      // rather than by Fast DDS's silence.
      RGMT_ASSIGN_OR_RETURN(SecurityFiles files,
                            FindSecurityFiles(options.security_dir, options.security_role));
      RGMT_ASSIGN_OR_RETURN(
          std::string bound,
          SecurityRunOf(std::filesystem::path(files.certificate).parent_path().string()));
      if (!bound.empty() && bound != options.run_id) {
        return InvalidArgumentError(where + ": the security folder " + options.security_dir +
                                    " is for run '" + bound + "', this process is of run '" +
                                    options.run_id +
                                    "' (give it run_id and runtime.run_nonce of the folder, or "
                                    "make a folder for this run)");
      }
      RGMT_ASSIGN_OR_RETURN(std::string ca_subject, IdentityCaSubject(options.security_dir));
      p->refusals_ =
          std::make_unique<RefusalListener>(where + ", secured as " + options.security_role,
                                            std::move(ca_subject), FastDdsLogRequested());
    } else if (FastDdsLogRequested()) {
      p->refusals_ = std::make_unique<RefusalListener>(
          where + ", pid " + std::to_string(::getpid()), "", true);
    }
    if (options.transport == DdsTransport::kShm) {
      if (const std::optional<ShmOwner> other =
              ForeignShmOwner(options.domain_id, "/dev/shm", ::getuid())) {
        return FailedPreconditionError(
            where + ": its shared-memory files belong to " + other->user + " (" + other->file +
            "), and Fast DDS 2.9.1 lets only their creator write them (eProsima/Fast-DDS#3557): "
            "this process would discover nobody. Leave runtime.bus.dds_domain_id at -1 (rgmt train "
            "then takes a domain of this user's) or set another");
      }
      StatusOr<std::unique_ptr<ShmDiscoveryLock>> lock =
          ShmDiscoveryLock::Acquire(options.domain_id, "/dev/shm");
      if (lock.ok()) {
        p->discovery_lock_ = std::move(lock).value();
      } else {
        RGMT_LOG(WARNING) << where << ": " << lock.status().message()
                          << " (a SIGKILL of another participant may then split discovery)";
      }
    }
    p->participant_ = factory->create_participant(options.domain_id, pq, p->refusals_.get(),
                                                  dds::StatusMask::none());
    if (p->participant_ != nullptr && FastDdsLogRequested()) {
      std::ostringstream line;
      line << where << ", pid " << ::getpid() << ": this participant is "
           << p->participant_->guid().guidPrefix << " (participant id "
           << pq.wire_protocol().participant_id << ")";
      RGMT_LOG(INFO) << line.str();
    }
    if (p->participant_ == nullptr) {
      // Fast DDS 2.9.1 keeps a participant that failed to start registered under its id:
      // another participant of this process on that id would fail too.
      MarkShmParticipantIdUnusable(pq.wire_protocol().participant_id);
      if (!options.security_dir.empty()) {
        return InvalidArgumentError(
            where + ": Fast DDS refused the secured participant (security folder '" +
            options.security_dir + "', role " + options.security_role + "; see its log above)");
      }
      return InternalError(where + ": Fast DDS refused the participant (see its log above)");
    }
    p->type_ = dds::TypeSupport(new BytesType(options.max_message_bytes));
    if (ReturnCode_t rc = p->type_.register_type(p->participant_); rc != ReturnCode_t::RETCODE_OK) {
      return InternalError(where + ": register_type: " + ToString(rc));
    }
    p->publisher_ =
        p->participant_->create_publisher(dds::PublisherQos(), nullptr, dds::StatusMask::none());
    p->subscriber_ =
        p->participant_->create_subscriber(dds::SubscriberQos(), nullptr, dds::StatusMask::none());
    if (p->publisher_ == nullptr || p->subscriber_ == nullptr) {
      return InternalError(where + ": Fast DDS refused the publisher or subscriber");
    }
    return p;
  }

  ~Participant() {
    if (participant_ == nullptr) return;
    if (publisher_ != nullptr) participant_->delete_publisher(publisher_);
    if (subscriber_ != nullptr) participant_->delete_subscriber(subscriber_);
    for (auto& [name, entry] : topics_) participant_->delete_topic(entry.first);
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  StatusOr<dds::DataWriter*> CreateWriter(const std::string& name, QosKind kind) {
    std::lock_guard<std::mutex> lock(mu_);
    RGMT_ASSIGN_OR_RETURN(dds::Topic * topic, AcquireTopicLocked(name));
    dds::DataWriter* writer = publisher_->create_datawriter(topic, MakeWriterQos(kind, options_),
                                                            nullptr, dds::StatusMask::none());
    if (writer == nullptr) {
      ReleaseTopicLocked(name);
      return InternalError("bus topic '" + name + "': Fast DDS refused the " + QosKindName(kind) +
                           " writer (see its log above)");
    }
    return writer;
  }

  StatusOr<dds::DataReader*> CreateReader(const std::string& name, QosKind kind,
                                          int queue_capacity) {
    std::lock_guard<std::mutex> lock(mu_);
    RGMT_ASSIGN_OR_RETURN(dds::Topic * topic, AcquireTopicLocked(name));
    dds::DataReader* reader = subscriber_->create_datareader(
        topic, MakeReaderQos(kind, options_, queue_capacity), nullptr, dds::StatusMask::none());
    if (reader == nullptr) {
      ReleaseTopicLocked(name);
      return InternalError("bus topic '" + name + "': Fast DDS refused the " + QosKindName(kind) +
                           " reader (see its log above)");
    }
    return reader;
  }

  void DeleteWriter(const std::string& name, dds::DataWriter* writer) {
    std::lock_guard<std::mutex> lock(mu_);
    publisher_->delete_datawriter(writer);
    ReleaseTopicLocked(name);
  }

  void DeleteReader(const std::string& name, dds::DataReader* reader) {
    std::lock_guard<std::mutex> lock(mu_);
    subscriber_->delete_datareader(reader);
    ReleaseTopicLocked(name);
  }

  const DdsBusOptions& options() const { return options_; }
  uint64_t refused() const { return refusals_ ? refusals_->refused() : 0; }

 private:
  explicit Participant(const DdsBusOptions& options) : options_(options) {}

  // A DDS participant holds one Topic per name: shared by its writers and readers.
  StatusOr<dds::Topic*> AcquireTopicLocked(const std::string& name) {
    auto it = topics_.find(name);
    if (it != topics_.end()) {
      ++it->second.second;
      return it->second.first;
    }
    dds::Topic* topic = participant_->create_topic(name, type_.get_type_name(), dds::TopicQos());
    if (topic == nullptr) {
      return InternalError("bus topic '" + name + "': Fast DDS refused the topic");
    }
    topics_[name] = {topic, 1};
    return topic;
  }

  void ReleaseTopicLocked(const std::string& name) {
    auto it = topics_.find(name);
    if (it == topics_.end()) return;
    if (--it->second.second == 0) {
      participant_->delete_topic(it->second.first);
      topics_.erase(it);
    }
  }

  const DdsBusOptions options_;
  std::unique_ptr<ShmDiscoveryLock>
      discovery_lock_;  // kShm; released after participant_ is deleted
  std::unique_ptr<RefusalListener>
      refusals_;  // secured only; outlives participant_ (declared first)
  dds::DomainParticipant* participant_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  dds::TypeSupport type_;
  std::mutex mu_;  // entity creation and deletion, topics_
  std::map<std::string, std::pair<dds::Topic*, int>> topics_;
};

namespace {

class DdsPublisher final : public Publisher {
 public:
  DdsPublisher(std::shared_ptr<DdsBus::Participant> participant, std::string name, QosKind kind,
               dds::DataWriter* writer)
      : participant_(std::move(participant)),
        name_(std::move(name)),
        kind_(kind),
        writer_(writer) {}
  ~DdsPublisher() override { participant_->DeleteWriter(name_, writer_); }

  Status Publish(std::string_view bytes, Duration timeout) override {
    BytesSample sample;
    sample.out = bytes;
    return Write(&sample, bytes.size(), timeout);
  }

  Status PublishMessage(const google::protobuf::MessageLite& message, Duration timeout) override {
    if (!message.IsInitialized()) {
      ++failed_;
      return InvalidArgumentError("bus topic '" + name_ + "': a " + message.GetTypeName() +
                                  " did not serialize (a required field is missing)");
    }
    BytesSample sample;
    sample.message = &message;
    sample.message_bytes = message.ByteSizeLong();
    return Write(&sample, sample.message_bytes, timeout);
  }

  Status Flush(Duration timeout) override {
    const ReturnCode_t rc = writer_->wait_for_acknowledgments(Duration_t(timeout.count()));
    if (rc == ReturnCode_t::RETCODE_OK) return OkStatus();
    return DeadlineExceededError("bus topic '" + name_ +
                                 "': not every message acknowledged after " +
                                 std::to_string(timeout.count()) + " s (" + ToString(rc) + ")");
  }

  int NumMatched() const override {
    dds::PublicationMatchedStatus status;
    if (writer_->get_publication_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
    return status.current_count;
  }
  PublisherCounters counters() const override {
    return {published_.load(), timed_out_.load(), failed_.load()};
  }
  const std::string& topic() const override { return name_; }

 private:
  // Writes `sample` (`bytes` long), retrying one blocking slice at a time until `timeout`.
  Status Write(BytesSample* sample, size_t bytes, Duration timeout) {
    const size_t max_bytes = participant_->options().max_message_bytes;
    if (bytes > max_bytes) {
      ++failed_;
      return InvalidArgumentError("bus topic '" + name_ + "': message of " + std::to_string(bytes) +
                                  " bytes is over the bus's " + std::to_string(max_bytes) +
                                  "-byte limit");
    }
    const Clock::time_point deadline = DeadlineAfter(timeout);
    for (;;) {
      // Each try blocks up to max_blocking_time (publish_slice_s) for history room.
      const ReturnCode_t rc = writer_->write(sample, rtps::InstanceHandle_t());
      if (rc == ReturnCode_t::RETCODE_OK) {
        ++published_;
        return OkStatus();
      }
      const bool full =
          rc == ReturnCode_t::RETCODE_TIMEOUT || rc == ReturnCode_t::RETCODE_OUT_OF_RESOURCES;
      if (!full) {
        ++failed_;
        return InternalError("bus topic '" + name_ + "': write: " + ToString(rc));
      }
      if (Clock::now() >= deadline) {
        const uint64_t n = ++timed_out_;
        return DeadlineExceededError("bus topic '" + name_ + "': no room in the " +
                                     QosKindName(kind_) + " writer's history after " +
                                     std::to_string(timeout.count()) +
                                     " s (a subscriber is not acknowledging); message dropped (" +
                                     std::to_string(n) + " so far)");
      }
    }
  }

  std::shared_ptr<DdsBus::Participant> participant_;
  const std::string name_;
  const QosKind kind_;
  dds::DataWriter* const writer_;
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> timed_out_{0};
  std::atomic<uint64_t> failed_{0};
};

class DdsSubscriber final : public Subscriber {
 public:
  static constexpr size_t kRecycleMinBytes = size_t{64} << 10;  // smaller: not worth it

  DdsSubscriber(std::shared_ptr<DdsBus::Participant> participant, std::string name, QosKind kind,
                dds::DataReader* reader, size_t capacity)
      : participant_(std::move(participant)),
        name_(std::move(name)),
        kind_(kind),
        reader_(reader),
        capacity_(capacity) {
    thread_ = std::thread([this] { ReaderLoop(); });
  }

  ~DdsSubscriber() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    room_cv_.notify_all();
    stop_condition_.set_trigger_value(true);
    thread_.join();
    participant_->DeleteReader(name_, reader_);
  }

  std::optional<std::string> Take(Duration timeout) override {
    std::unique_lock<std::mutex> lock(mu_);
    if (!data_cv_.wait_until(lock, DeadlineAfter(timeout), [this] { return !queue_.empty(); })) {
      return std::nullopt;
    }
    std::string message = std::move(queue_.front());
    queue_.pop_front();
    lock.unlock();
    room_cv_.notify_all();
    return message;
  }

  bool TakeInto(Duration timeout, std::string* out) override {
    std::unique_lock<std::mutex> lock(mu_);
    if (!data_cv_.wait_until(lock, DeadlineAfter(timeout), [this] { return !queue_.empty(); })) {
      return false;
    }
    out->swap(queue_.front());  // the front now holds the caller's old buffer
    // buffers in use never exceed queue + caller + reader: keep that many, no more
    if (queue_.front().capacity() >= kRecycleMinBytes && spares_.size() <= capacity_) {
      spares_.push_back(std::move(queue_.front()));
    }
    queue_.pop_front();
    lock.unlock();
    room_cv_.notify_all();
    return true;
  }

  std::vector<std::string> TakeAll() override {
    std::vector<std::string> out;
    {
      std::lock_guard<std::mutex> lock(mu_);
      out.reserve(queue_.size());
      for (std::string& m : queue_) out.push_back(std::move(m));
      queue_.clear();
    }
    room_cv_.notify_all();
    return out;
  }

  int NumMatched() const override {
    dds::SubscriptionMatchedStatus status;
    if (reader_->get_subscription_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
    return status.current_count;
  }
  SubscriberCounters counters() const override {
    std::lock_guard<std::mutex> lock(mu_);
    return counters_;
  }
  void CountRejected() override {
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_.rejected;
  }
  const std::string& topic() const override { return name_; }

 private:
  // Waits on the reader's data-available condition (or the stop guard) and drains it.
  void ReaderLoop() {
    dds::WaitSet wait_set;
    dds::StatusCondition& data_condition = reader_->get_statuscondition();
    data_condition.set_enabled_statuses(dds::StatusMask::data_available());
    wait_set.attach_condition(data_condition);
    wait_set.attach_condition(stop_condition_);
    while (!Stopping()) {
      dds::ConditionSeq active;
      // the timeout only bounds a missed wake-up; data and stop wake it at once
      wait_set.wait(active, Duration_t(0.25));
      Drain();
    }
    wait_set.detach_condition(stop_condition_);
    wait_set.detach_condition(data_condition);
  }

  // Moves every available sample into the queue. A stream waits for room first: while the
  // queue is full, samples stay in the DDS reader and its unacknowledged history holds the
  // publisher back.
  void Drain() {
    BytesSample& sample = sample_;
    dds::SampleInfo info;
    for (;;) {
      if (kind_ == QosKind::kStream && !WaitForRoom()) return;
      if (sample.in.capacity() < kRecycleMinBytes) {
        std::lock_guard<std::mutex> lock(mu_);
        if (!spares_.empty()) {
          sample.in.swap(spares_.back());
          spares_.pop_back();
        }
      }
      if (reader_->take_next_sample(&sample, &info) != ReturnCode_t::RETCODE_OK) return;
      if (!info.valid_data) continue;
      std::unique_lock<std::mutex> lock(mu_);
      if (stop_) return;
      if (sample.malformed) {
        ++counters_.rejected;
        continue;
      }
      if (queue_.size() >= capacity_) {
        queue_.pop_front();
        ++counters_.dropped;
      }
      queue_.push_back(std::move(sample.in));
      ++counters_.received;
      lock.unlock();
      data_cv_.notify_all();
    }
  }

  bool WaitForRoom() {
    std::unique_lock<std::mutex> lock(mu_);
    room_cv_.wait(lock, [this] { return stop_ || queue_.size() < capacity_; });
    return !stop_;
  }

  bool Stopping() {
    std::lock_guard<std::mutex> lock(mu_);
    return stop_;
  }

  std::shared_ptr<DdsBus::Participant> participant_;
  const std::string name_;
  const QosKind kind_;
  dds::DataReader* const reader_;
  const size_t capacity_;
  dds::GuardCondition stop_condition_;
  BytesSample sample_;               // reader thread only: the take buffer, kept across wake-ups
  mutable std::mutex mu_;            // guards everything below
  std::condition_variable data_cv_;  // a message was queued
  std::condition_variable room_cv_;  // a message was taken, or stop
  std::deque<std::string> queue_;
  std::vector<std::string> spares_;  // buffers handed back by TakeInto, reused by Drain
  SubscriberCounters counters_;
  bool stop_ = false;
  std::thread thread_;  // last: starts after every member exists
};

}  // namespace

Status DdsBusOptions::Validate() const {
  RGMT_RETURN_IF_ERROR(ValidateRunId(run_id));
  const auto bad = [](const std::string& field, const std::string& value, const std::string& rule) {
    return InvalidArgumentError("dds bus " + field + " (" + value + ") " + rule);
  };
  if (domain_id < 0 || domain_id > 232) {
    return bad("domain_id", std::to_string(domain_id), "must be in 0..232");
  }
  if (max_message_bytes < 1 || max_message_bytes > BytesType::kMaxPayloadLimit) {
    return bad("max_message_bytes", std::to_string(max_message_bytes), "must be in 1..2^30");
  }
  if (transport == DdsTransport::kShm &&
      (shm_segment_bytes < kMinShmSegment || shm_segment_bytes > kMaxShmSegment)) {
    return bad("shm_segment_bytes", std::to_string(shm_segment_bytes), "must be in 1 MiB..4 GiB");
  }
  if (!(lease_duration_s >= 0.5)) {
    return bad("lease_duration_s", std::to_string(lease_duration_s), "must be >= 0.5");
  }
  if (stream_depth < 1) return bad("stream_depth", std::to_string(stream_depth), "must be >= 1");
  if (best_effort_depth < 1) {
    return bad("best_effort_depth", std::to_string(best_effort_depth), "must be >= 1");
  }
  if (!(heartbeat_period_s > 0) || heartbeat_period_s >= lease_duration_s) {
    return bad("heartbeat_period_s", std::to_string(heartbeat_period_s),
               "must be > 0 and below lease_duration_s");
  }
  if (!(publish_slice_s >= 0.001 && publish_slice_s <= 10)) {
    return bad("publish_slice_s", std::to_string(publish_slice_s), "must be in 0.001..10");
  }
  if (transport == DdsTransport::kUdp) {
    if (udp_socket_buffer_bytes < 65536 || udp_socket_buffer_bytes > (size_t{1} << 30)) {
      return bad("udp_socket_buffer_bytes", std::to_string(udp_socket_buffer_bytes),
                 "must be in 64 KiB..1 GiB");
    }
    if (!discovery_server.empty()) {
      rtps::RemoteServerList_t servers;
      RGMT_RETURN_IF_ERROR(ParseDiscoveryServer(discovery_server, &servers));
      if (!initial_peers.empty()) {
        return bad("initial_peers", initial_peers.front() + ",...",
                   "and discovery_server exclude each other");
      }
      if (!security_dir.empty()) {
        return bad(
            "discovery_server", discovery_server,
            "cannot be used on a secured bus: Fast DDS 2.9.1's Discovery Server is not secured "
            "(that came in 2.10); give the hosts as runtime.bus.initial_peers instead");
      }
    }
    for (const std::string& peer : initial_peers) {
      in_addr addr{};
      if (::inet_pton(AF_INET, peer.c_str(), &addr) != 1)
        return bad("initial_peers", peer, "must be IPv4 addresses");
    }
    if (initial_peers_range < 1 || initial_peers_range > 120) {
      return bad("initial_peers_range", std::to_string(initial_peers_range), "must be in 1..120");
    }
  } else if (!discovery_server.empty()) {
    return bad("discovery_server", discovery_server,
               "is for the UDP transport; shared memory discovers by itself");
  } else if (!initial_peers.empty()) {
    return bad("initial_peers", initial_peers.front() + ",...", "are for the UDP transport");
  }
  if (!security_dir.empty()) {
    if (security_role.empty()) {
      return InvalidArgumentError("dds bus security_dir (" + security_dir +
                                  ") is set but this process has no role");
    }
    RGMT_RETURN_IF_ERROR(FindSecurityFiles(security_dir, security_role).status());
  }
  return OkStatus();
}

DdsBus::DdsBus(DdsBusOptions options, std::shared_ptr<Participant> participant)
    : Bus(options.run_id), options_(std::move(options)), participant_(std::move(participant)) {}

DdsBus::~DdsBus() = default;

uint64_t DdsBus::refused_participants() const { return participant_->refused(); }

namespace {
// Fast DDS's own log entries (transport and discovery faults), in this process's log with
// their category, so that a bus fault names the process it happened in.
class FastDdsLogToRgmtLog : public eprosima::fastdds::dds::LogConsumer {
 public:
  void Consume(const eprosima::fastdds::dds::Log::Entry& e) override {
    using eprosima::fastdds::dds::Log;
    const std::string line = std::string("fastdds ") +
                             (e.context.category ? e.context.category : "?") + ": " + e.message +
                             " (" + (e.context.function ? e.context.function : "?") + ")";
    if (e.kind == Log::Error) {
      RGMT_LOG(ERROR) << line;
    } else if (e.kind == Log::Warning) {
      RGMT_LOG(WARNING) << line;
    } else {
      RGMT_LOG(INFO) << line;
    }
  }
};

// Once per process: Fast DDS logs through FastDdsLogToRgmtLog, at the level that
// RGMT_FASTDDS_LOG names (error, warning or info; error when unset).
void RouteFastDdsLog() {
  static std::once_flag once;
  std::call_once(once, [] {
    using eprosima::fastdds::dds::Log;
    const char* env = std::getenv("RGMT_FASTDDS_LOG");
    const std::string level = env != nullptr ? env : "";
    Log::ClearConsumers();
    Log::RegisterConsumer(std::make_unique<FastDdsLogToRgmtLog>());
    Log::SetVerbosity(level == "info" ? Log::Info : level == "warning" ? Log::Warning : Log::Error);
  });
}
}  // namespace

StatusOr<std::unique_ptr<DdsBus>> DdsBus::Create(DdsBusOptions options) {
  RGMT_RETURN_IF_ERROR(options.Validate());
  if (options.transport == DdsTransport::kShm) {
    if (const char* env = std::getenv("ROS_DISCOVERY_SERVER"); env != nullptr && *env != '\0') {
      RGMT_LOG(WARNING) << "ROS_DISCOVERY_SERVER=" << env
                        << " is set: Fast DDS turns a shared-memory participant into a "
                           "discovery client that cannot reach it; unset it for SHM runs";
    }
  }
  RouteFastDdsLog();
  RGMT_ASSIGN_OR_RETURN(std::shared_ptr<Participant> participant, Participant::Create(options));
  return std::unique_ptr<DdsBus>(new DdsBus(std::move(options), std::move(participant)));
}

StatusOr<std::unique_ptr<Publisher>> DdsBus::CreatePublisher(const std::string& topic,
                                                             QosKind qos) {
  RGMT_RETURN_IF_ERROR(ValidateTopicName(topic));
  if (!options_.security_dir.empty()) {
    // Fast DDS would refuse the writer too (permissions.p7s); this names why.
    RGMT_ASSIGN_OR_RETURN(std::vector<std::string> allowed,
                          RolePublishTopics(options_.security_role));
    if (std::find(allowed.begin(), allowed.end(), topic) == allowed.end()) {
      return FailedPreconditionError("bus topic '" + topic + "': the " + options_.security_role +
                                     " role may not publish it (security permissions)");
    }
  }
  const std::string name = FullTopicName(run_id(), topic);
  RGMT_ASSIGN_OR_RETURN(dds::DataWriter * writer, participant_->CreateWriter(name, qos));
  return std::unique_ptr<Publisher>(new DdsPublisher(participant_, name, qos, writer));
}

StatusOr<std::unique_ptr<Subscriber>> DdsBus::CreateSubscriber(const std::string& topic,
                                                               QosKind qos, int queue_capacity) {
  RGMT_RETURN_IF_ERROR(ValidateTopicName(topic));
  if (queue_capacity < 1) {
    return InvalidArgumentError("bus topic '" + topic + "': queue_capacity (" +
                                std::to_string(queue_capacity) + ") must be >= 1");
  }
  const std::string name = FullTopicName(run_id(), topic);
  RGMT_ASSIGN_OR_RETURN(dds::DataReader * reader,
                        participant_->CreateReader(name, qos, queue_capacity));
  return std::unique_ptr<Subscriber>(
      new DdsSubscriber(participant_, name, qos, reader, static_cast<size_t>(queue_capacity)));
}

}  // namespace rgmt::bus
