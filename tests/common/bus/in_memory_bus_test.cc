#include "common/bus/in_memory_bus.h"

#include <google/protobuf/wrappers.pb.h>
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "common/bus/typed.h"
#include "tests/common/bus/bus_test_util.h"

namespace rgmt::bus {
namespace {

using testing::CheckPattern;
using testing::PatternMessage;

std::unique_ptr<InMemoryBus> NewBus(const std::shared_ptr<InMemoryDomain>& domain,
                                    const std::string& run_id = "run") {
  InMemoryBusOptions o;
  o.run_id = run_id;
  o.domain = domain;
  o.max_message_bytes = 1 << 20;
  StatusOr<std::unique_ptr<InMemoryBus>> bus = InMemoryBus::Create(o);
  EXPECT_TRUE(bus.ok()) << bus.status().ToString();
  return std::move(bus).value();
}

TEST(InMemoryBusTest, LatestStateLateJoinerGetsLastMessage) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  auto pub = bus->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub->Publish("v1", Duration(0)).ok());
  ASSERT_TRUE(pub->Publish("v2", Duration(0)).ok());
  auto late = bus->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  EXPECT_EQ(late->Take(Duration(1)).value_or(""), "v2");
  EXPECT_FALSE(late->Take(Duration(0.01)).has_value());
  // capacity 1: an unread message is replaced by a newer one, and counted
  ASSERT_TRUE(pub->Publish("v3", Duration(0)).ok());
  ASSERT_TRUE(pub->Publish("v4", Duration(0)).ok());
  EXPECT_EQ(late->Take(Duration(1)).value_or(""), "v4");
  EXPECT_EQ(late->counters().received, 3u);
  EXPECT_EQ(late->counters().dropped, 1u);
}

TEST(InMemoryBusTest, LatestStateIsGoneWithItsPublisher) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  {
    auto pub = bus->CreatePublisher("table", QosKind::kLatestState).value();
    ASSERT_TRUE(pub->Publish("t1", Duration(0)).ok());
  }
  auto late = bus->CreateSubscriber("table", QosKind::kLatestState, 1).value();
  EXPECT_FALSE(late->Take(Duration(0.01)).has_value());
}

TEST(InMemoryBusTest, StreamKeepsOrderAndLosesNothing) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  auto sub = bus->CreateSubscriber("chunks", QosKind::kStream, 3).value();
  auto pub = bus->CreatePublisher("chunks", QosKind::kStream).value();
  constexpr int kN = 2000;
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i)
      ASSERT_TRUE(pub->Publish(PatternMessage(i, 64), Duration(30)).ok());
  });
  for (int i = 0; i < kN; ++i) {
    std::optional<std::string> m = sub->Take(Duration(30));
    ASSERT_TRUE(m.has_value()) << "message " << i;
    uint64_t seq = 0;
    ASSERT_TRUE(CheckPattern(*m, &seq));
    ASSERT_EQ(seq, static_cast<uint64_t>(i));
  }
  producer.join();
  EXPECT_EQ(sub->counters().received, static_cast<uint64_t>(kN));
  EXPECT_EQ(sub->counters().dropped, 0u);
  EXPECT_EQ(pub->counters().published, static_cast<uint64_t>(kN));
}

TEST(InMemoryBusTest, StreamBackPressureTimesOutAndCounts) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  auto sub = bus->CreateSubscriber("chunks", QosKind::kStream, 2).value();
  auto pub = bus->CreatePublisher("chunks", QosKind::kStream).value();
  ASSERT_TRUE(pub->Publish("a", Duration(0)).ok());
  ASSERT_TRUE(pub->Publish("b", Duration(0)).ok());
  const Status full = pub->Publish("c", Duration(0.05));
  EXPECT_EQ(full.code(), StatusCode::kDeadlineExceeded) << full.ToString();
  EXPECT_NE(full.message().find("rgmt/run/chunks"), std::string::npos);
  EXPECT_EQ(pub->counters().timed_out, 1u);
  EXPECT_EQ(sub->Take(Duration(1)).value_or(""), "a");
  EXPECT_TRUE(pub->Publish("d", Duration(1)).ok());
  EXPECT_EQ(sub->TakeAll(), (std::vector<std::string>{"b", "d"}));
  // a blocked publisher wakes when the subscriber makes room
  ASSERT_TRUE(pub->Publish("e", Duration(0)).ok());
  ASSERT_TRUE(pub->Publish("f", Duration(0)).ok());
  std::thread consumer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    sub->Take(Duration(1));
  });
  EXPECT_TRUE(pub->Publish("g", Duration(30)).ok());
  consumer.join();
  // a subscriber that goes away releases the publisher
  std::thread closer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    sub.reset();
  });
  EXPECT_TRUE(pub->Publish("h", Duration(30)).ok());
  closer.join();
}

TEST(InMemoryBusTest, StreamLateJoinerGetsOnlyNewMessages) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  auto pub = bus->CreatePublisher("reports", QosKind::kStream).value();
  ASSERT_TRUE(pub->Publish("old", Duration(0)).ok());  // nobody listens: accepted, gone
  auto sub = bus->CreateSubscriber("reports", QosKind::kStream, 4).value();
  ASSERT_TRUE(pub->Publish("new", Duration(0)).ok());
  EXPECT_EQ(sub->TakeAll(), (std::vector<std::string>{"new"}));
}

TEST(InMemoryBusTest, BestEffortDropsOldestAndNeverBlocks) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  auto sub = bus->CreateSubscriber("heartbeat", QosKind::kBestEffort, 2).value();
  auto pub = bus->CreatePublisher("heartbeat", QosKind::kBestEffort).value();
  for (const char* m : {"1", "2", "3", "4"}) ASSERT_TRUE(pub->Publish(m, Duration(0)).ok());
  EXPECT_EQ(sub->TakeAll(), (std::vector<std::string>{"3", "4"}));
  EXPECT_EQ(sub->counters().dropped, 2u);
  EXPECT_EQ(sub->counters().received, 4u);
}

TEST(InMemoryBusTest, RunIdsDoNotMix) {
  auto domain = InMemoryBus::NewDomain();
  auto a = NewBus(domain, "run-a");
  auto b = NewBus(domain, "run-b");
  auto sub_b = b->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto sub_a = a->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto pub_a = a->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub_a->Publish("for a", Duration(0)).ok());
  EXPECT_EQ(sub_a->Take(Duration(1)).value_or(""), "for a");
  EXPECT_FALSE(sub_b->Take(Duration(0.05)).has_value());
  EXPECT_EQ(sub_b->NumMatched(), 0);
  EXPECT_EQ(pub_a->NumMatched(), 1);
  EXPECT_EQ(pub_a->topic(), "rgmt/run-a/weights");
}

TEST(InMemoryBusTest, DomainsAreIsolatedAndTheDefaultIsShared) {
  auto x = NewBus(InMemoryBus::NewDomain());
  auto y = NewBus(InMemoryBus::NewDomain());
  auto sub = y->CreateSubscriber("t", QosKind::kStream, 4).value();
  auto pub = x->CreatePublisher("t", QosKind::kStream).value();
  ASSERT_TRUE(pub->Publish("x", Duration(0)).ok());
  EXPECT_FALSE(sub->Take(Duration(0.02)).has_value());
  auto d1 = InMemoryBus::Create({}).value();
  auto d2 = InMemoryBus::Create({}).value();
  auto dsub = d2->CreateSubscriber("shared", QosKind::kStream, 4).value();
  auto dpub = d1->CreatePublisher("shared", QosKind::kStream).value();
  ASSERT_TRUE(dpub->Publish("hello", Duration(0)).ok());
  EXPECT_EQ(dsub->Take(Duration(1)).value_or(""), "hello");
}

TEST(InMemoryBusTest, RefusesBadNamesSizesAndMixedQos) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  EXPECT_EQ(bus->CreatePublisher("", QosKind::kStream).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(bus->CreatePublisher("a//b", QosKind::kStream).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(bus->CreatePublisher("bad name", QosKind::kStream).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(bus->CreateSubscriber("t", QosKind::kStream, 0).status().code(),
            StatusCode::kInvalidArgument);
  auto pub = bus->CreatePublisher("t", QosKind::kStream).value();
  const StatusOr<std::unique_ptr<Subscriber>> mixed =
      bus->CreateSubscriber("t", QosKind::kLatestState, 1);
  ASSERT_FALSE(mixed.ok());
  EXPECT_EQ(mixed.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(mixed.status().message().find("is stream, asked for latest-state"), std::string::npos);
  const Status big = pub->Publish(std::string((1 << 20) + 1, 'x'), Duration(0));
  EXPECT_EQ(big.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(pub->counters().failed, 1u);
  InMemoryBusOptions bad;
  bad.run_id = "no spaces";
  EXPECT_EQ(InMemoryBus::Create(bad).status().code(), StatusCode::kInvalidArgument);
}

TEST(InMemoryBusTest, TypedRoundTripAndMalformedIsRefusedAndCounted) {
  auto bus = NewBus(InMemoryBus::NewDomain());
  auto sub =
      TypedSubscriber<google::protobuf::BytesValue>::Create(*bus, "typed", QosKind::kStream, 8)
          .value();
  auto pub =
      TypedPublisher<google::protobuf::BytesValue>::Create(*bus, "typed", QosKind::kStream).value();
  auto raw = bus->CreatePublisher("typed", QosKind::kStream).value();
  google::protobuf::BytesValue msg;
  msg.set_value(PatternMessage(7, 1000));
  ASSERT_TRUE(raw->Publish("\xff\xff\xff\xff", Duration(1)).ok());  // not a protobuf
  ASSERT_TRUE(pub->Publish(msg, Duration(1)).ok());
  std::optional<google::protobuf::BytesValue> got = sub->Take(Duration(1));
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->value(), msg.value());
  EXPECT_EQ(sub->counters().rejected, 1u);
  EXPECT_EQ(sub->counters().received, 2u);
  ASSERT_TRUE(raw->Publish(std::string("\x0a\x05", 2), Duration(1)).ok());  // truncated
  ASSERT_TRUE(pub->Publish(msg, Duration(1)).ok());
  EXPECT_EQ(sub->TakeAll().size(), 1u);
  EXPECT_EQ(sub->counters().rejected, 2u);
  EXPECT_FALSE(sub->Take(Duration(0.01)).has_value());
}

}  // namespace
}  // namespace rgmt::bus
