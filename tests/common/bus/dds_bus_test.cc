// DdsBus in one process over shared memory, on a test-only domain of its own (TestDomainId).
#include "common/bus/dds_bus.h"

#include <google/protobuf/wrappers.pb.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <set>
#include <thread>

#include "common/bus/shm_cleanup.h"
#include "common/bus/typed.h"
#include "tests/common/bus/bus_test_util.h"

namespace rgmt::bus {
namespace {

using testing::CheckPattern;
using testing::PatternMessage;

bool WaitUntil(const std::function<bool()>& done, double timeout_s) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(Duration(timeout_s));
  while (!done()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

DdsBusOptions TestOptions(const std::string& run_id) {
  DdsBusOptions o;
  o.run_id = run_id;
  o.domain_id = testing::TestDomainId();
  o.transport = DdsTransport::kShm;
  o.shm_segment_bytes = size_t{16} << 20;
  o.max_message_bytes = size_t{6} << 20;
  return o;
}

std::unique_ptr<DdsBus> NewBus(const std::string& run_id) {
  StatusOr<std::unique_ptr<DdsBus>> bus = DdsBus::Create(TestOptions(run_id));
  EXPECT_TRUE(bus.ok()) << bus.status().ToString();
  return bus.ok() ? std::move(bus).value() : nullptr;
}

TEST(DdsBusTest, FourMiBMessageArrivesIntact) {
  const std::string run = testing::UniqueRunId("big");
  auto tx = NewBus(run);
  auto rx = NewBus(run);
  ASSERT_TRUE(tx && rx);
  auto sub = rx->CreateSubscriber("chunks", QosKind::kStream, 4).value();
  auto pub = tx->CreatePublisher("chunks", QosKind::kStream).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1 && sub->NumMatched() == 1; }, 20));
  const std::string message = PatternMessage(42, size_t{4} << 20);
  ASSERT_TRUE(pub->Publish(message, Duration(20)).ok());
  std::optional<std::string> got = sub->Take(Duration(20));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->size(), message.size());
  EXPECT_TRUE(*got == message);
  EXPECT_EQ(pub->topic(), "rgmt/" + run + "/chunks");
}

// A latest-state subscriber keeps the last queue_capacity messages, of all writers: a late
// joiner gets the last message of each of two writers (a reader history of one would keep
// only one of them).
TEST(DdsBusTest, LatestStateSubscriberKeepsTheLastMessageOfEachWriter) {
  const std::string run = testing::UniqueRunId("latest2");
  auto tx = NewBus(run);
  auto tx2 = NewBus(run);
  ASSERT_TRUE(tx && tx2);
  auto stop = tx->CreatePublisher("control", QosKind::kLatestState).value();
  auto running = tx2->CreatePublisher("control", QosKind::kLatestState).value();
  ASSERT_TRUE(stop->Publish("STOP", Duration(1)).ok());
  ASSERT_TRUE(running->Publish("RUN", Duration(1)).ok());
  auto rx = NewBus(run);
  ASSERT_TRUE(rx);
  auto late = rx->CreateSubscriber("control", QosKind::kLatestState, 4).value();
  ASSERT_TRUE(WaitUntil([&] { return late->NumMatched() == 2; }, 20));
  std::set<std::string> got;
  for (int i = 0; i < 2; ++i) {
    std::optional<std::string> m = late->Take(Duration(20));
    ASSERT_TRUE(m.has_value()) << "message " << i;
    got.insert(*m);
  }
  EXPECT_EQ(got, (std::set<std::string>{"RUN", "STOP"}));
}

TEST(DdsBusTest, LatestStateLateJoinerReceivesLastValue) {
  const std::string run = testing::UniqueRunId("latest");
  auto tx = NewBus(run);
  ASSERT_TRUE(tx);
  auto pub = tx->CreatePublisher("weights", QosKind::kLatestState).value();
  for (int v = 1; v <= 3; ++v) ASSERT_TRUE(pub->Publish("v" + std::to_string(v), Duration(1)).ok());
  auto rx = NewBus(run);
  ASSERT_TRUE(rx);
  auto late = rx->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  EXPECT_EQ(late->Take(Duration(20)).value_or("<none>"), "v3");
  ASSERT_TRUE(pub->Publish("v4", Duration(1)).ok());
  EXPECT_EQ(late->Take(Duration(20)).value_or("<none>"), "v4");
  EXPECT_FALSE(late->Take(Duration(0.2)).has_value());
}

TEST(DdsBusTest, StreamKeepsOrderAndLosesNothing) {
  const std::string run = testing::UniqueRunId("stream");
  auto tx = NewBus(run);
  auto rx = NewBus(run);
  ASSERT_TRUE(tx && rx);
  auto sub = rx->CreateSubscriber("chunks", QosKind::kStream, 2).value();
  auto pub = tx->CreatePublisher("chunks", QosKind::kStream).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1; }, 20));
  constexpr int kN = 300;
  std::atomic<int> publish_errors{0};
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i) {
      const Status s = pub->Publish(PatternMessage(i, 10000), Duration(30));
      if (!s.ok()) ++publish_errors;
    }
  });
  int received = 0;
  for (int i = 0; i < kN; ++i) {
    std::optional<std::string> m = sub->Take(Duration(30));
    if (!m.has_value()) break;
    uint64_t seq = 0;
    ASSERT_TRUE(CheckPattern(*m, &seq));
    EXPECT_EQ(seq, static_cast<uint64_t>(i));
    ++received;
    if (i % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));  // slow reader
  }
  producer.join();
  EXPECT_EQ(received, kN);
  EXPECT_EQ(publish_errors.load(), 0);
  EXPECT_EQ(sub->counters().received, static_cast<uint64_t>(kN));
  EXPECT_EQ(sub->counters().dropped, 0u);
  EXPECT_EQ(pub->counters().timed_out, 0u);
}

TEST(DdsBusTest, StreamBackPressureTimesOutCountsAndRecovers) {
  const std::string run = testing::UniqueRunId("pressure");
  auto tx = NewBus(run);
  auto rx = NewBus(run);
  ASSERT_TRUE(tx && rx);
  auto sub = rx->CreateSubscriber("chunks", QosKind::kStream, 1).value();
  auto pub = tx->CreatePublisher("chunks", QosKind::kStream).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1; }, 20));
  // nobody takes: queue (1) + reader history + writer history fill, then Publish times out
  int accepted = 0;
  Status last;
  for (int i = 0; i < 100 && last.ok(); ++i) {
    last = pub->Publish(PatternMessage(i, 1000), Duration(0.1));
    if (last.ok()) ++accepted;
  }
  ASSERT_EQ(last.code(), StatusCode::kDeadlineExceeded) << last.ToString();
  EXPECT_NE(last.message().find("message dropped"), std::string::npos);
  EXPECT_EQ(pub->counters().timed_out, 1u);
  EXPECT_GE(accepted, 1);
  // draining lets the writer go on, and nothing accepted was lost
  for (int i = 0; i < accepted; ++i) {
    std::optional<std::string> m = sub->Take(Duration(20));
    ASSERT_TRUE(m.has_value()) << "message " << i << " of " << accepted;
    uint64_t seq = 0;
    ASSERT_TRUE(CheckPattern(*m, &seq));
    EXPECT_EQ(seq, static_cast<uint64_t>(i));
  }
  EXPECT_TRUE(pub->Publish(PatternMessage(accepted + 1, 1000), Duration(20)).ok());
  EXPECT_TRUE(sub->Take(Duration(20)).has_value());
}

TEST(DdsBusTest, RecycledBuffersCarryTheRightBytes) {
  const std::string run = testing::UniqueRunId("recycle");
  auto tx = NewBus(run);
  auto rx = NewBus(run);
  ASSERT_TRUE(tx && rx);
  auto sub =
      TypedSubscriber<google::protobuf::BytesValue>::Create(*rx, "chunks", QosKind::kStream, 2)
          .value();
  auto raw_sub = rx->CreateSubscriber("raw", QosKind::kStream, 2).value();
  auto pub =
      TypedPublisher<google::protobuf::BytesValue>::Create(*tx, "chunks", QosKind::kStream).value();
  auto raw_pub = tx->CreatePublisher("raw", QosKind::kStream).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1 && raw_pub->NumMatched() == 1; }, 20));
  // sizes up and down, so a recycled buffer is sometimes bigger, sometimes smaller
  const size_t sizes[] = {size_t{2} << 20, 100000, 1500000, 70000, size_t{3} << 20, 65536, 9};
  constexpr int kN = 28;
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i) {
      google::protobuf::BytesValue msg;
      msg.set_value(PatternMessage(i, sizes[i % 7]));
      EXPECT_TRUE(pub->Publish(msg, Duration(30)).ok());
      EXPECT_TRUE(raw_pub->Publish(msg.value(), Duration(30)).ok());
    }
  });
  google::protobuf::BytesValue got;
  std::string bytes;
  for (int i = 0; i < kN; ++i) {
    ASSERT_TRUE(sub->Take(Duration(30), &got)) << "message " << i;
    uint64_t seq = 0;
    EXPECT_TRUE(CheckPattern(got.value(), &seq));
    EXPECT_EQ(seq, static_cast<uint64_t>(i));
    EXPECT_EQ(got.value().size(), std::max<size_t>(8, sizes[i % 7]));
    ASSERT_TRUE(raw_sub->TakeInto(Duration(30), &bytes)) << "raw message " << i;
    EXPECT_TRUE(bytes == got.value());
  }
  producer.join();
}

TEST(DdsBusTest, TypedSubscriberRefusesAndCountsMalformed) {
  const std::string run = testing::UniqueRunId("typed");
  auto bus = NewBus(run);
  ASSERT_TRUE(bus);
  auto sub =
      TypedSubscriber<google::protobuf::BytesValue>::Create(*bus, "typed", QosKind::kStream, 8)
          .value();
  auto pub =
      TypedPublisher<google::protobuf::BytesValue>::Create(*bus, "typed", QosKind::kStream).value();
  auto raw = bus->CreatePublisher("typed", QosKind::kStream).value();
  ASSERT_TRUE(WaitUntil([&] { return raw->NumMatched() == 1 && pub->NumMatched() == 1; }, 20));
  ASSERT_TRUE(raw->Publish("\xff\xff\xff\xff", Duration(5)).ok());
  google::protobuf::BytesValue msg;
  msg.set_value(PatternMessage(9, 5000));
  ASSERT_TRUE(pub->Publish(msg, Duration(5)).ok());
  std::optional<google::protobuf::BytesValue> got = sub->Take(Duration(20));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->value(), msg.value());
  EXPECT_EQ(sub->counters().rejected, 1u);
}

TEST(DdsBusTest, OtherRunIdIsNotReceived) {
  const std::string run_a = testing::UniqueRunId("runa");
  const std::string run_b = testing::UniqueRunId("runb");
  auto a = NewBus(run_a);
  auto b = NewBus(run_b);
  ASSERT_TRUE(a && b);
  auto sub_b = b->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto sub_a = a->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto pub_a = a->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub_a->Publish("for a", Duration(1)).ok());
  EXPECT_EQ(sub_a->Take(Duration(20)).value_or("<none>"), "for a");
  EXPECT_FALSE(sub_b->Take(Duration(0.5)).has_value());
  EXPECT_EQ(sub_b->NumMatched(), 0);
}

TEST(DdsBusTest, BestEffortDelivers) {
  const std::string run = testing::UniqueRunId("best");
  auto tx = NewBus(run);
  auto rx = NewBus(run);
  ASSERT_TRUE(tx && rx);
  auto sub = rx->CreateSubscriber("heartbeat", QosKind::kBestEffort, 4).value();
  auto pub = tx->CreatePublisher("heartbeat", QosKind::kBestEffort).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1; }, 20));
  // best effort may lose some: send until one arrives
  bool arrived = false;
  for (int i = 0; i < 200 && !arrived; ++i) {
    ASSERT_TRUE(pub->Publish("beat", Duration(0)).ok());
    arrived = sub->Take(Duration(0.1)).has_value();
  }
  EXPECT_TRUE(arrived);
}

TEST(DdsBusTest, OptionsAreValidated) {
  DdsBusOptions o = TestOptions("v");
  o.domain_id = 300;
  EXPECT_NE(o.Validate().message().find("domain_id (300) must be in 0..232"), std::string::npos);
  o = TestOptions("v");
  o.shm_segment_bytes = 1000;
  EXPECT_NE(o.Validate().message().find("shm_segment_bytes (1000)"), std::string::npos);
  o = TestOptions("v");
  o.discovery_server = "127.0.0.1:11811";
  EXPECT_NE(o.Validate().message().find("is for the UDP transport"), std::string::npos);
  o = TestOptions("v");
  o.transport = DdsTransport::kUdp;
  o.discovery_server = "127.0.0.1";
  EXPECT_NE(o.Validate().message().find("must be host:port"), std::string::npos);
  o.discovery_server = "127.0.0.1:99999";
  EXPECT_NE(o.Validate().message().find("port (99999) must be in 1..65535"), std::string::npos);
  o = TestOptions("bad id");
  EXPECT_EQ(DdsBus::Create(o).status().code(), StatusCode::kInvalidArgument);
  auto bus = NewBus(testing::UniqueRunId("limits"));
  ASSERT_TRUE(bus);
  auto pub = bus->CreatePublisher("t", QosKind::kStream).value();
  const Status big = pub->Publish(std::string((size_t{6} << 20) + 1, 'x'), Duration(0));
  EXPECT_EQ(big.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(big.message().find("over the bus's"), std::string::npos);
}

TEST(DdsBusTest, EndpointsMayOutliveTheBus) {
  const std::string run = testing::UniqueRunId("outlive");
  auto bus = NewBus(run);
  ASSERT_TRUE(bus);
  auto sub = bus->CreateSubscriber("t", QosKind::kLatestState, 1).value();
  auto pub = bus->CreatePublisher("t", QosKind::kLatestState).value();
  bus.reset();
  ASSERT_TRUE(pub->Publish("still here", Duration(1)).ok());
  EXPECT_EQ(sub->Take(Duration(20)).value_or("<none>"), "still here");
}

// Leaves no shared-memory files of this process behind.
class ShmCleanupEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    ShmCleanupOptions o;
    o.min_age_s = 0;
    o.only_pids = {::getpid()};
    (void)RemoveLeftoverShmFiles(o);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new ShmCleanupEnvironment);

}  // namespace
}  // namespace rgmt::bus
