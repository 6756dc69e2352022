#include "common/protocol/protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/bus/in_memory_bus.h"

namespace rgmt::protocol {
namespace {

wire::TrajectoryChunk GoodChunk(int E = 2, int T = 3, int obs = 4, int critic = 5, int act = 2) {
  wire::TrajectoryChunk c;
  c.set_actor_id(1);
  c.set_policy_version(7);
  c.set_num_envs(E);
  c.set_horizon(T);
  c.set_obs_dim(obs);
  c.set_critic_dim(critic);
  c.set_action_dim(act);
  const int n = E * T;
  std::vector<float> f(static_cast<size_t>(std::max({obs, critic, act}) * n), 0.5f);
  PackArray(f.data(), static_cast<size_t>(obs * n), c.mutable_actor_obs());
  PackArray(f.data(), static_cast<size_t>(critic * n), c.mutable_critic_obs());
  PackArray(f.data(), static_cast<size_t>(act * n), c.mutable_actions());
  PackArray(f.data(), static_cast<size_t>(act * n), c.mutable_mean());
  PackArray(f.data(), static_cast<size_t>(act * n), c.mutable_std());
  PackArray(f.data(), static_cast<size_t>(n), c.mutable_log_prob());
  PackArray(f.data(), static_cast<size_t>(n), c.mutable_reward());
  std::vector<uint8_t> flags(static_cast<size_t>(n), 0);
  for (auto* field :
       {c.mutable_failure(), c.mutable_timeout(), c.mutable_diverged(), c.mutable_role()}) {
    PackArray(flags.data(), flags.size(), field);
  }
  std::vector<int32_t> idx(static_cast<size_t>(n), 3);
  PackArray(idx.data(), idx.size(), c.mutable_clip());
  PackArray(idx.data(), idx.size(), c.mutable_bin());
  PackArray(f.data(), static_cast<size_t>(critic * E), c.mutable_last_critic_obs());
  return c;
}

TEST(ProtocolTest, HeaderChecksNameTheMismatch) {
  HeaderStamper stamper("run-a", MakeSenderId("test"));
  wire::Header h;
  stamper.Stamp("weights", &h);
  EXPECT_EQ(h.sequence(), 1u);
  stamper.Stamp("weights", &h);
  EXPECT_EQ(h.sequence(), 2u);
  Refusal why = Refusal::kBadContents;
  EXPECT_TRUE(CheckHeader(h, true, "run-a", &why).ok());
  Status s = CheckHeader(h, true, "run-b", &why);
  EXPECT_EQ(why, Refusal::kOtherRun);
  EXPECT_EQ(s.message(), "run id 'run-a', this run is 'run-b'");
  h.set_schema_version(kSchemaVersion + 1);
  s = CheckHeader(h, true, "run-a", &why);
  EXPECT_EQ(why, Refusal::kOtherSchema);
  EXPECT_NE(s.message().find("schema version 2, this build speaks 1"), std::string::npos)
      << s.message();
  EXPECT_EQ(CheckHeader(wire::Header(), false, "run-a", &why).message(), "no header");
}

TEST(ProtocolTest, ChunkSizesMustAgree) {
  EXPECT_TRUE(CheckChunk(GoodChunk()).ok());
  wire::TrajectoryChunk c = GoodChunk();
  c.mutable_critic_obs()->resize(c.critic_obs().size() - 4);
  EXPECT_EQ(CheckChunk(c).message(), "critic_obs has 116 bytes, its dims say 120");
  c = GoodChunk();
  c.set_num_envs(3);
  EXPECT_FALSE(CheckChunk(c).ok());
  c = GoodChunk();
  (*c.mutable_role())[2] = 5;
  EXPECT_EQ(CheckChunk(c).message(), "role[2] (5) must be <= 1");
  c = GoodChunk();
  const float nan = std::nanf("");
  std::memcpy(c.mutable_reward()->data() + 4, &nan, 4);
  EXPECT_EQ(CheckChunk(c).message(), "reward[1] is not finite");
  c = GoodChunk();
  const int32_t neg = -1;
  std::memcpy(c.mutable_bin()->data(), &neg, 4);
  EXPECT_EQ(CheckChunk(c).message(), "bin holds a negative index");
  c = GoodChunk();
  c.add_episodes()->set_role(2);
  EXPECT_EQ(CheckChunk(c).message(), "episodes[0].role (2) must be 0 or 1");
  // Reward terms travel by name: one name per sum.
  c = GoodChunk();
  c.add_term_sum(1.0);
  c.add_term_sum(2.0);
  c.add_term_names("body_pos");
  EXPECT_EQ(CheckChunk(c).message(), "term_sum has 2 values for 1 term_names");
  c.add_term_names("");
  EXPECT_EQ(CheckChunk(c).message(), "term_names[1] is empty");
  (*c.mutable_term_names())[1] = "a_term_of_another_build";
  EXPECT_TRUE(CheckChunk(c).ok());
}

TEST(ProtocolTest, WeightsAndTablesFitTheReceiver) {
  wire::PolicyWeights w;
  w.set_version(3);
  w.set_num_params(4);
  const float p[4] = {1, 2, 3, 4};
  PackArray(p, 4, w.mutable_params());
  EXPECT_TRUE(CheckWeights(w, 4).ok());
  EXPECT_EQ(CheckWeights(w, 5).message(),
            "num_params (4) is not this network's 5 (another policy config?)");
  w.mutable_params()->resize(12);
  EXPECT_EQ(CheckWeights(w, 4).message(), "params has 12 bytes, its dims say 16");

  wire::SamplingTable t;
  t.set_library_clips(10);
  t.set_library_crc(99);
  t.set_through_version(-1);
  t.add_acquisition_clips(0);
  t.add_acquisition_clips(9);
  t.add_probabilities(0.25);
  t.add_probabilities(0.75);
  EXPECT_TRUE(CheckSamplingTable(t, 10, 99).ok());
  EXPECT_NE(CheckSamplingTable(t, 10, 98).message().find(
                "every process of a run must load the same motions"),
            std::string::npos);
  t.add_consolidation_clips(10);
  EXPECT_EQ(CheckSamplingTable(t, 10, 99).message(), "consolidation clip 10 is out of range");
  t.clear_consolidation_clips();
  t.set_probabilities(0, 0.5);
  EXPECT_EQ(CheckSamplingTable(t, 10, 99).message(), "probabilities sum to 1.250000, not 1");
}

// A live mocap frame reaches the policy and the robot's joint targets: wrong sizes, a NaN
// anywhere or a zero quaternion are refused.
TEST(ProtocolTest, MocapFramesMustBeWholeAndFinite) {
  wire::MocapFrame f;
  f.set_timestamp_s(1.5);
  for (int i = 0; i < 3; ++i) f.add_root_pos(0.1);
  f.add_root_quat(1);
  for (int i = 0; i < 3; ++i) f.add_root_quat(0);
  for (int i = 0; i < sim::kNumJoints; ++i) f.add_joint_pos(0.2);
  EXPECT_TRUE(CheckMocapFrame(f).ok());
  wire::MocapFrame short_frame = f;
  short_frame.mutable_joint_pos()->RemoveLast();
  EXPECT_NE(CheckMocapFrame(short_frame).message().find("has 3 + 4 + 28"), std::string::npos);
  wire::MocapFrame nan_joint = f;
  nan_joint.set_joint_pos(7, std::nan(""));
  EXPECT_NE(CheckMocapFrame(nan_joint).message().find("not finite"), std::string::npos);
  wire::MocapFrame inf_time = f;
  inf_time.set_timestamp_s(INFINITY);
  EXPECT_NE(CheckMocapFrame(inf_time).message().find("timestamp_s"), std::string::npos);
  wire::MocapFrame zero_quat = f;
  zero_quat.set_root_quat(0, 0);
  EXPECT_NE(CheckMocapFrame(zero_quat).message().find("norm 0"), std::string::npos);
}

TEST(ProtocolTest, PackUnpackRoundTrips) {
  const std::vector<float> v = {1.5f, -2.f, 3.25f};
  std::string bytes;
  PackArray(v.data(), v.size(), &bytes);
  std::vector<float> back(3);
  EXPECT_TRUE(UnpackArray(bytes, back.data(), back.size()));
  EXPECT_EQ(back, v);
  EXPECT_FALSE(UnpackArray(bytes, back.data(), 2));
}

// One typed descriptor per row of bus::kRunTopics, each with its own message type.
TEST(ProtocolTest, EveryBusTopicHasOneTypedDescriptor) {
  const std::vector<std::pair<std::string, std::string>> all = AllTopics();
  ASSERT_EQ(all.size(), std::size(bus::kRunTopics));
  std::set<std::string> names, types;
  for (const auto& [name, type] : all) {
    names.insert(name);
    types.insert(type);
    EXPECT_EQ(type.rfind("rgmt.wire.", 0), 0u) << type;
  }
  EXPECT_EQ(names.size(), all.size());
  EXPECT_EQ(types.size(), all.size());
  for (const bus::TopicSpec& t : bus::kRunTopics)
    EXPECT_EQ(names.count(std::string(t.name)), 1u) << t.name;
  EXPECT_EQ(kWeights.name(), "weights");
  EXPECT_EQ(kTrajectories.qos(), bus::QosKind::kStream);
  EXPECT_EQ(kHeartbeats.qos(), bus::QosKind::kBestEffort);
}

// The inbox hands out only good messages and counts each refusal by reason.
TEST(ProtocolTest, InboxRefusesAndCountsWithoutCrashing) {
  bus::InMemoryBusOptions o;
  o.run_id = "run-a";
  o.domain = bus::InMemoryBus::NewDomain();
  auto bus = bus::InMemoryBus::Create(o).value();
  auto in = Inbox<wire::PolicyWeights>::Create(
                *bus, protocol::kWeights, 16,
                [](const wire::PolicyWeights& w) { return CheckWeights(w, 2); })
                .value();
  auto raw = bus->CreatePublisher(protocol::kWeights.name(), protocol::kWeights.qos()).value();
  auto typed = protocol::MakePublisher(*bus, protocol::kWeights).value();
  HeaderStamper ours("run-a", "learner-x"), theirs("run-b", "learner-y");
  const float p[2] = {1, 2};
  auto make = [&](HeaderStamper& s, int n) {
    wire::PolicyWeights w;
    s.Stamp(protocol::kWeights, w.mutable_header());
    w.set_version(1);
    w.set_num_params(n);
    PackArray(p, static_cast<size_t>(n), w.mutable_params());
    return w;
  };
  ASSERT_TRUE(raw->Publish("\xff\xff\xff not a protobuf", bus::Duration(1)).ok());
  ASSERT_TRUE(typed->Publish(make(theirs, 2), bus::Duration(1)).ok());
  wire::PolicyWeights old_schema = make(ours, 2);
  old_schema.mutable_header()->set_schema_version(0);
  ASSERT_TRUE(typed->Publish(old_schema, bus::Duration(1)).ok());
  ASSERT_TRUE(typed->Publish(make(ours, 1), bus::Duration(1)).ok());
  ASSERT_TRUE(typed->Publish(make(ours, 2), bus::Duration(1)).ok());
  wire::PolicyWeights got;
  ASSERT_TRUE(in->Take(bus::Duration(1), &got));
  EXPECT_EQ(got.header().sender(), "learner-x");
  EXPECT_EQ(got.num_params(), 2);
  EXPECT_FALSE(in->Take(bus::Duration(0.01), &got));
  const RefusalCounts r = in->refusals();
  EXPECT_EQ(r.unparsed, 1u);
  EXPECT_EQ(r.other_run, 1u);
  EXPECT_EQ(r.other_schema, 1u);
  EXPECT_EQ(r.bad_contents, 1u);
  EXPECT_EQ(r.total(), 4u);
}

TEST(ProtocolTest, FreezeWatchKeepsTheLongestSilenceOverItsLimitUntilAnsweredAfterIt) {
  FreezeWatch w(2.0);
  w.Tick(10.0);
  w.Tick(11.0);
  w.Tick(13.0);  // 2.0 s: not over the limit
  EXPECT_EQ(w.froze_s(), 0.0);
  w.Tick(16.5);
  w.Tick(17.0);
  EXPECT_DOUBLE_EQ(w.froze_s(), 3.5);
  w.ClearIfEndedBefore(16.0);  // an answer to what was sent during the freeze: kept
  EXPECT_DOUBLE_EQ(w.froze_s(), 3.5);
  w.Tick(19.5);  // a shorter freeze does not replace the longest, but ends later
  EXPECT_DOUBLE_EQ(w.froze_s(), 3.5);
  w.ClearIfEndedBefore(19.0);
  EXPECT_DOUBLE_EQ(w.froze_s(), 3.5);
  w.ClearIfEndedBefore(19.6);
  EXPECT_EQ(w.froze_s(), 0.0);
  w.Tick(20.0);
  EXPECT_EQ(w.froze_s(), 0.0);
}

TEST(ProtocolTest, LivenessMarksSilentActorsLostOnceAndRevives) {
  LivenessTracker t(2.0);
  t.Seen(3, 10.0);
  t.Seen(1, 10.5);
  EXPECT_EQ(t.Alive(), (std::vector<int>{1, 3}));
  EXPECT_TRUE(t.Update(12.0).empty());
  EXPECT_EQ(t.Update(12.1), std::vector<int>{3});
  EXPECT_TRUE(t.Update(12.2).empty());  // reported once
  EXPECT_FALSE(t.alive(3));
  EXPECT_EQ(t.Update(13.0), std::vector<int>{1});
  t.Seen(3, 14.0);
  EXPECT_TRUE(t.alive(3));
  EXPECT_EQ(t.num_alive(), 1);
  EXPECT_DOUBLE_EQ(t.Silence(3, 15.0), 1.0);
  EXPECT_TRUE(std::isinf(t.Silence(9, 15.0)));
}

}  // namespace
}  // namespace rgmt::protocol
