#include "common/bus/make_bus.h"

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <string>
#include <thread>

#include "common/bus/in_memory_bus.h"
#include "common/bus/security.h"
#include "tests/common/bus/bus_test_util.h"
#include "tests/testing/testing.h"

namespace rgmt::bus {
namespace {

// Unset (-1), the domain follows the bus run id: the same for every process of a run, in
// 1..99 (never the tests' 100..199), and runs with other nonces spread over the range.
TEST(MakeBusTest, AnUnsetDomainIsDerivedFromTheBusRunId) {
  config::RuntimeConfig rt;
  EXPECT_EQ(rt.bus().dds_domain_id(), -1);
  rt.set_run_nonce("a1b2c3");
  StatusOr<DdsBusOptions> o = DdsBusOptionsFromConfig(rt, "small");
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_EQ(o->domain_id, RunDomainId("small.a1b2c3"));
  EXPECT_EQ(DdsBusOptionsFromConfig(rt, "small")->domain_id, o->domain_id);
  std::set<int> seen;
  for (int i = 0; i < 200; ++i) {
    const int d = RunDomainId("small." + std::to_string(i));
    EXPECT_GE(d, 1);
    EXPECT_LE(d, 99);
    seen.insert(d);
  }
  EXPECT_GT(seen.size(), 60u);  // 200 draws over 99 values: ~86 distinct
  rt.mutable_bus()->set_dds_domain_id(0);
  EXPECT_EQ(DdsBusOptionsFromConfig(rt, "small")->domain_id, 0);
}

TEST(MakeBusTest, OptionsFollowTheRuntimeConfig) {
  config::RuntimeConfig rt;
  rt.mutable_bus()->set_dds_domain_id(17);
  rt.mutable_bus()->set_shm_segment_mb(128);
  rt.mutable_bus()->set_lease_duration_s(3.0);
  StatusOr<DdsBusOptions> shm = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_TRUE(shm.ok()) << shm.status().ToString();
  EXPECT_EQ(shm->domain_id, 17);
  EXPECT_EQ(shm->transport, DdsTransport::kShm);
  EXPECT_EQ(shm->shm_segment_bytes, size_t{128} << 20);
  EXPECT_EQ(shm->lease_duration_s, 3.0);
  EXPECT_EQ(shm->run_id, "run1");
  rt.mutable_bus()->set_transport(config::UDP);
  rt.mutable_bus()->set_discovery_server("10.0.0.5:11811");
  StatusOr<DdsBusOptions> udp = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_TRUE(udp.ok()) << udp.status().ToString();
  EXPECT_EQ(udp->transport, DdsTransport::kUdp);
  EXPECT_EQ(udp->discovery_server, "10.0.0.5:11811");
  rt.mutable_bus()->set_discovery_server("nowhere");
  const StatusOr<DdsBusOptions> bad = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("runtime: discovery server 'nowhere' must be host:port"),
            std::string::npos)
      << bad.status().message();
  rt.mutable_bus()->set_transport(config::INPROCESS);
  EXPECT_EQ(DdsBusOptionsFromConfig(rt, "run1").status().code(), StatusCode::kInvalidArgument);
}

// Unicast discovery hosts; a secured bus needs a role and no discovery server (Fast DDS
// 2.9.1 cannot secure one), and a security folder that exists.
TEST(MakeBusTest, InitialPeersAndSecurityOptions) {
  config::RuntimeConfig rt;
  rt.mutable_bus()->set_transport(config::UDP);
  rt.mutable_bus()->set_initial_peers("10.0.0.1, 10.0.0.2,");
  rt.mutable_bus()->set_initial_peers_range(48);
  StatusOr<DdsBusOptions> o = DdsBusOptionsFromConfig(rt, "run1");
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_EQ(o->initial_peers, (std::vector<std::string>{"10.0.0.1", "10.0.0.2"}));
  EXPECT_EQ(o->initial_peers_range, 48);
  rt.mutable_bus()->set_initial_peers("node-3");
  StatusOr<DdsBusOptions> name = DdsBusOptionsFromConfig(rt, "run1");
  EXPECT_EQ(name.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(name.status().message().find("initial_peers (node-3) must be IPv4 addresses"),
            std::string::npos)
      << name.status().message();
  rt.mutable_bus()->set_initial_peers("10.0.0.1");
  rt.mutable_bus()->set_discovery_server("10.0.0.5:11811");
  EXPECT_EQ(DdsBusOptionsFromConfig(rt, "run1").status().code(), StatusCode::kInvalidArgument);
  rt.mutable_bus()->clear_initial_peers();
  rgmt::testing::TempDir dir;
  ASSERT_TRUE(InitSecurityDir(dir.File("sec"), {}).ok());
  rt.mutable_security()->set_dir(dir.File("sec"));
  StatusOr<DdsBusOptions> no_role = DdsBusOptionsFromConfig(rt, "run1");
  EXPECT_NE(no_role.status().message().find("no security role"), std::string::npos)
      << no_role.status().message();
  StatusOr<DdsBusOptions> server = DdsBusOptionsFromConfig(rt, "run1", "actor");
  EXPECT_EQ(server.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(server.status().message().find("2.10"), std::string::npos) << server.status().message();
  rt.mutable_bus()->clear_discovery_server();
  StatusOr<DdsBusOptions> secured = DdsBusOptionsFromConfig(rt, "run1", "actor");
  ASSERT_TRUE(secured.ok()) << secured.status().ToString();
  EXPECT_EQ(secured->security_role, "actor");
  rt.mutable_security()->set_dir(dir.File("missing"));
  EXPECT_EQ(DdsBusOptionsFromConfig(rt, "run1", "actor").status().code(), StatusCode::kNotFound);
  rt.mutable_bus()->set_transport(config::INPROCESS);
  EXPECT_EQ(MakeBus(rt, "run1", "actor").status().code(), StatusCode::kInvalidArgument);
}

TEST(MakeBusTest, InProcessBusesOfOneProcessMeet) {
  config::RuntimeConfig rt;
  rt.mutable_bus()->set_transport(config::INPROCESS);
  const std::string run = testing::UniqueRunId("inproc");
  auto a = MakeBus(rt, run).value();
  auto b = MakeBus(rt, run).value();
  auto sub = b->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto pub = a->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub->Publish("w", Duration(1)).ok());
  EXPECT_EQ(sub->Take(Duration(1)).value_or(""), "w");
}

// runtime.run_nonce is part of the bus identity: buses of one run id with different nonces
// never meet (two runs of one config); an empty nonce is the run id alone.
TEST(MakeBusTest, TheRunNonceSeparatesRunsOfOneRunId) {
  config::RuntimeConfig rt;
  rt.mutable_bus()->set_transport(config::INPROCESS);
  const std::string run = testing::UniqueRunId("nonce");
  EXPECT_EQ(BusRunId(rt, run), run);
  config::RuntimeConfig first = rt, second = rt;
  first.set_run_nonce(NewRunNonce());
  second.set_run_nonce(NewRunNonce());
  ASSERT_EQ(first.run_nonce().size(), 12u);
  ASSERT_NE(first.run_nonce(), second.run_nonce());
  EXPECT_EQ(BusRunId(first, run), run + "." + first.run_nonce());
  auto a = MakeBus(first, run).value();
  auto b = MakeBus(second, run).value();
  auto a2 = MakeBus(first, run).value();
  EXPECT_EQ(a->run_id(), run + "." + first.run_nonce());
  auto sub_b = b->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto sub_a2 = a2->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto pub = a->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(pub->Publish("w", Duration(1)).ok());
  EXPECT_EQ(sub_a2->Take(Duration(1)).value_or(""), "w");
  EXPECT_FALSE(sub_b->Take(Duration(0.2)).has_value()) << "another nonce heard this run";
  config::RuntimeConfig bad = rt;
  bad.set_run_nonce("a.b");
  const StatusOr<std::unique_ptr<Bus>> refused = MakeBus(bad, run);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("runtime.run_nonce 'a.b' has '.'"), std::string::npos)
      << refused.status().message();
  bad.mutable_bus()->set_transport(config::SHM);
  EXPECT_EQ(DdsBusOptionsFromConfig(bad, run).status().code(), StatusCode::kInvalidArgument);
}

TEST(MakeBusTest, ShmBusFromDefaults) {
  config::RuntimeConfig rt;
  rt.mutable_bus()->set_dds_domain_id(testing::TestDomainId());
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
