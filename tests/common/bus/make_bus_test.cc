#include "common/bus/make_bus.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "common/bus/in_memory_bus.h"
#include "tests/common/bus/bus_test_util.h"

namespace rgmt::bus {
namespace {

TEST(MakeBusTest, OptionsFollowTheRuntimeConfig) {
  config::RuntimeConfig rt;
  rt.set_dds_domain_id(17);
  rt.set_shm_segment_mb(128);
  rt.set_lease_duration_s(3.0);
  StatusOr<DdsBusOptions> shm = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_TRUE(shm.ok()) << shm.status().ToString();
  EXPECT_EQ(shm->domain_id, 17);
  EXPECT_EQ(shm->transport, DdsTransport::kShm);
  EXPECT_EQ(shm->shm_segment_bytes, size_t{128} << 20);
  EXPECT_EQ(shm->lease_duration_s, 3.0);
  EXPECT_EQ(shm->run_id, "run1");
  rt.set_transport(config::UDP);
  rt.set_discovery_server("10.0.0.5:11811");
  StatusOr<DdsBusOptions> udp = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_TRUE(udp.ok()) << udp.status().ToString();
  EXPECT_EQ(udp->transport, DdsTransport::kUdp);
  EXPECT_EQ(udp->discovery_server, "10.0.0.5:11811");
  rt.set_discovery_server("nowhere");
  const StatusOr<DdsBusOptions> bad = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("runtime: discovery server 'nowhere' must be host:port"),
            std::string::npos)
      << bad.status().message();
  rt.set_transport(config::INPROCESS);
  EXPECT_EQ(DdsBusOptionsFromConfig(rt, "run1").status().code(), StatusCode::kInvalidArgument);
}

TEST(MakeBusTest, InProcessBusesOfOneProcessMeet) {
  config::RuntimeConfig rt;
  rt.set_transport(config::INPROCESS);
  const std::string run = testing::UniqueRunId("inproc");
  auto a = MakeBus(rt, run).value();
  auto b = MakeBus(rt, run).value();
  auto sub = b->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto pub = a->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub->Publish("w", Duration(1)).ok());
  EXPECT_EQ(sub->Take(Duration(1)).value_or(""), "w");
}

TEST(MakeBusTest, ShmBusFromDefaults) {
  config::RuntimeConfig rt;
  rt.set_dds_domain_id(testing::TestDomainId());
  const std::string run = testing::UniqueRunId("shm");
  StatusOr<std::unique_ptr<Bus>> bus = MakeBus(rt, run);
  ASSERT_TRUE(bus.ok()) << bus.status().ToString();
  auto sub = (*bus)->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto pub = (*bus)->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub->Publish("w", Duration(1)).ok());
  EXPECT_EQ(sub->Take(Duration(30)).value_or("<none>"), "w");
  EXPECT_EQ((*bus)->max_message_bytes(), size_t{64} << 20);
}

}  // namespace
}  // namespace rgmt::bus
