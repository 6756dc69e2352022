// DDS-Security on the bus (common/bus/security.h): the folder `rgmt security init` makes,
// secured participants that talk, strangers (no certificate, another CA's certificate)
// whose messages are never read, roles that may publish only their own topics, and UDP
// traffic without plaintext (read off the loopback interface with a packet socket).
#include "common/bus/security.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <thread>

#include "common/bus/bytes_type.h"
#include "common/bus/dds_bus.h"
#include "common/bus/dds_qos.h"
#include "common/util/files.h"
#include "tests/common/bus/bus_test_util.h"
#include "tests/testing/testing.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <filesystem>

namespace rgmt::bus {
namespace {

namespace dds = eprosima::fastdds::dds;

bool WaitUntil(const std::function<bool()>& done, double timeout_s) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(Duration(timeout_s));
  while (!done()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

DdsBusOptions Options(const std::string& run_id, DdsTransport transport, const std::string& dir,
                      const std::string& role) {
  DdsBusOptions o;
  o.run_id = run_id;
  o.domain_id = testing::TestDomainId();
  o.transport = transport;
  o.localhost_only = true;
  o.shm_segment_bytes = size_t{8} << 20;
  o.max_message_bytes = size_t{1} << 20;
  o.security_dir = dir;
  o.security_role = role;
  return o;
}

std::unique_ptr<DdsBus> NewBus(const DdsBusOptions& o) {
  StatusOr<std::unique_ptr<DdsBus>> bus = DdsBus::Create(o);
  EXPECT_TRUE(bus.ok()) << bus.status().ToString();
  return bus.ok() ? std::move(bus).value() : nullptr;
}

class SecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_.File("sec");
    other_ca_ = tmp_.File("other");
    ASSERT_TRUE(InitSecurityDir(dir_, {}).ok());
    ASSERT_TRUE(InitSecurityDir(other_ca_, {}).ok());
  }
  rgmt::testing::TempDir tmp_;
  std::string dir_, other_ca_;
};

TEST_F(SecurityTest, InitMakesAFolderThatVerifiesAndKeepsKeysPrivate) {
  EXPECT_TRUE(VerifySecurityDir(dir_).ok());
  for (const std::string& role : SecurityRoles()) {
    StatusOr<SecurityFiles> f = FindSecurityFiles(dir_, role);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    struct stat st;
    ASSERT_EQ(::stat(f->private_key.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u) << f->private_key;
  }
  // Each role's grant names its certificate's subject and its own topics only.
  const std::string permissions = ReadFile(dir_ + "/permissions.xml").value();
  const std::string ca_subject =
      IdentityCaSubject(dir_).value();  // "/O=rgmt/OU=run 1a2b3c4d/CN=rgmt run CA"
  const std::string unit = ca_subject.substr(ca_subject.find("OU=") + 3, 12);
  EXPECT_NE(permissions.find("<subject_name>CN=actor,OU=" + unit + ",O=rgmt</subject_name>"),
            std::string::npos)
      << ca_subject << "\n"
      << permissions;
  EXPECT_NE(IdentityCaSubject(other_ca_).value(), ca_subject);
  EXPECT_NE(permissions.find("<topic>rgmt/*/weights</topic>"), std::string::npos);
  const size_t actor = permissions.find("<grant name=\"actor\">");
  const size_t actor_end = permissions.find("</grant>", actor);
  ASSERT_NE(actor, std::string::npos);
  EXPECT_EQ(permissions.substr(actor, actor_end - actor).find("weights"), std::string::npos);

  // A folder is never replaced by accident; --force makes a new CA; nothing is left beside it.
  const std::string ca = ReadFile(dir_ + "/ca.pem").value();
  const Status again = InitSecurityDir(dir_, {});
  EXPECT_EQ(again.code(), StatusCode::kFailedPrecondition) << again.ToString();
  EXPECT_EQ(ReadFile(dir_ + "/ca.pem").value(), ca);
  SecurityInitOptions force;
  force.force = true;
  ASSERT_TRUE(InitSecurityDir(dir_, force).ok());
  EXPECT_NE(ReadFile(dir_ + "/ca.pem").value(), ca);
  EXPECT_TRUE(VerifySecurityDir(dir_).ok());
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(tmp_.path()))
    entries += e.path().filename() != "" ? 1 : 0;
  EXPECT_EQ(entries, 4) << "only sec/, other/ and their CA keys in the parent folder";
  // The CA key is beside the folder, private, and nowhere inside it.
  struct stat key_st;
  ASSERT_EQ(::stat(CaKeyPath(dir_).c_str(), &key_st), 0) << CaKeyPath(dir_);
  EXPECT_EQ(key_st.st_mode & 0777, 0600u);
  EXPECT_EQ(CaKeyPath(dir_), tmp_.File("sec.ca.key"));
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find("ca.key"), std::string::npos) << e.path();
  }
  EXPECT_EQ(InitSecurityDir(tmp_.File("bad"),
                            [] {
                              SecurityInitOptions o;
                              o.valid_days = 0;
                              return o;
                            }())
                .code(),
            StatusCode::kInvalidArgument);
}

// A folder kept past its validity: every process refuses it at start (the bus does not
// come up; a process exits 2), naming the certificate and the day it expired, before Fast
// DDS would refuse the handshakes without a word. Not yet valid is named the same way.
TEST_F(SecurityTest, AnExpiredCertificateIsRefusedAtStartNamingTheDate) {
  SecurityInitOptions past;
  past.start_days = -3;
  past.valid_days = 1;  // expired two days ago
  const std::string expired = tmp_.File("expired");
  ASSERT_TRUE(InitSecurityDir(expired, past).ok());
  const Status v = VerifySecurityRole(expired, "actor");
  ASSERT_EQ(v.code(), StatusCode::kInvalidArgument) << v.ToString();
  EXPECT_NE(v.message().find("/ca.pem: expired on "), std::string::npos) << v.message();
  EXPECT_NE(v.message().find("rgmt security init DIR --force"), std::string::npos) << v.message();
  const StatusOr<std::unique_ptr<DdsBus>> bus = DdsBus::Create(
      Options(testing::UniqueRunId("expired"), DdsTransport::kShm, expired, "actor"));
  ASSERT_FALSE(bus.ok());
  EXPECT_EQ(bus.status().code(), StatusCode::kInvalidArgument);  // exit 2 in a process main
  EXPECT_NE(bus.status().message().find("expired on "), std::string::npos)
      << bus.status().message();

  SecurityInitOptions future;
  future.start_days = 2;
  const std::string early = tmp_.File("early");
  ASSERT_TRUE(InitSecurityDir(early, future).ok());
  const Status e = VerifySecurityRole(early, "learner");
  EXPECT_NE(e.message().find(": not valid before "), std::string::npos) << e.message();
}

TEST_F(SecurityTest, VerifyNamesTheFileThatDoesNotVerify) {
  // Another CA's certificate for the actor.
  ASSERT_TRUE(
      WriteFileAtomic(dir_ + "/actor/cert.pem", ReadFile(other_ca_ + "/actor/cert.pem").value())
          .ok());
  Status s = VerifySecurityDir(dir_);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("actor/cert.pem"), std::string::npos) << s.message();
  ASSERT_TRUE(InitSecurityDir(dir_,
                              [] {
                                SecurityInitOptions o;
                                o.force = true;
                                return o;
                              }())
                  .ok());
  // A permissions document changed after signing (the actor may now publish weights).
  std::string p7s = ReadFile(dir_ + "/permissions.p7s").value();
  const size_t at = p7s.find("rgmt/*/trajectories");
  ASSERT_NE(at, std::string::npos);
  p7s.replace(at, 19, "rgmt/*/weights*****");
  ASSERT_TRUE(WriteFileAtomic(dir_ + "/permissions.p7s", p7s).ok());
  s = VerifySecurityDir(dir_);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("permissions.p7s"), std::string::npos) << s.message();
  ASSERT_TRUE(WriteFileAtomic(dir_ + "/actor/permissions.p7s", p7s).ok());
  s = VerifySecurityRole(dir_, "actor");
  EXPECT_NE(s.message().find("actor/permissions.p7s"), std::string::npos) << s.message();
  // A secured participant refuses the tampered document too (Fast DDS verifies it).
  const std::string run = testing::UniqueRunId("tampered");
  StatusOr<std::unique_ptr<DdsBus>> bus =
      DdsBus::Create(Options(run, DdsTransport::kShm, dir_, "actor"));
  EXPECT_FALSE(bus.ok());
  // Missing files and unknown roles are named.
  ASSERT_TRUE(std::filesystem::remove(dir_ + "/learner/key.pem"));
  StatusOr<SecurityFiles> missing = FindSecurityFiles(dir_, "learner");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("learner/key.pem"), std::string::npos)
      << missing.status().message();
  EXPECT_EQ(FindSecurityFiles(dir_, "root").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DdsBus::Create(Options(run, DdsTransport::kShm, dir_, "")).status().code(),
            StatusCode::kInvalidArgument);
}

// A role's folder alone (what a node that runs only actors is given): it holds one private
// key, verifies as that role only, and its participant talks to the whole folder's learner.
TEST_F(SecurityTest, ARoleFolderAloneHoldsOneKeyAndSecuresThatRole) {
  const std::string node = tmp_.File("node/actor");
  std::filesystem::create_directories(tmp_.File("node"));
  std::filesystem::copy(dir_ + "/actor", node, std::filesystem::copy_options::recursive);
  int keys = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(tmp_.File("node")))
    keys += e.path().filename().string().find("key") != std::string::npos;
  EXPECT_EQ(keys, 1) << "only the actor's key.pem";
  EXPECT_TRUE(VerifySecurityDir(node).ok()) << VerifySecurityDir(node).ToString();
  const Status wrong = VerifySecurityRole(node, "learner");
  EXPECT_EQ(wrong.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(wrong.message().find("is the 'actor' role's certificate, not 'learner''s"),
            std::string::npos)
      << wrong.message();

  const std::string run = testing::UniqueRunId("rolefolder");
  auto learner = NewBus(Options(run, DdsTransport::kShm, dir_, "learner"));
  auto actor = NewBus(Options(run, DdsTransport::kShm, node, "actor"));
  ASSERT_TRUE(learner && actor);
  auto sub = actor->CreateSubscriber("weights", QosKind::kLatestState, 4).value();
  auto pub = learner->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1 && sub->NumMatched() == 1; }, 30));
  ASSERT_TRUE(pub->Publish(testing::PatternMessage(7, 256), Duration(10)).ok());
  std::string m;
  ASSERT_TRUE(sub->TakeInto(Duration(10), &m));
  uint64_t seq = 0;
  EXPECT_TRUE(testing::CheckPattern(m, &seq));
  EXPECT_EQ(seq, 7u);
}

// A folder made for one run: its grants name that run's topics (deploy's mocap grant stays
// open), each run role's folder says which run, its participants talk, and a process of
// another run (another nonce) is refused at start naming both runs.
TEST_F(SecurityTest, AFolderForOneRunGrantsOnlyThatRun) {
  SecurityInitOptions o;
  const std::string run = testing::UniqueRunId("bound") + ".c0ffee";
  o.bus_run_id = run;
  const std::string bound = tmp_.File("bound");
  ASSERT_TRUE(InitSecurityDir(bound, o).ok());
  const std::string permissions = ReadFile(bound + "/permissions.xml").value();
  EXPECT_NE(permissions.find("<topic>rgmt/" + run + "/weights</topic>"), std::string::npos);
  EXPECT_NE(permissions.find("<topic>rgmt/" + run + "/*</topic>"), std::string::npos);
  EXPECT_EQ(permissions.find("<topic>rgmt/*/weights</topic>"), std::string::npos) << permissions;
  EXPECT_NE(permissions.find("<topic>rgmt/*/mocap</topic>"), std::string::npos);
  EXPECT_EQ(SecurityRunOf(bound).value(), run);
  EXPECT_EQ(SecurityRunOf(bound + "/actor").value(), run);
  EXPECT_EQ(SecurityRunOf(dir_).value(), "");  // a folder for any run

  auto learner = NewBus(Options(run, DdsTransport::kShm, bound, "learner"));
  auto actor = NewBus(Options(run, DdsTransport::kShm, bound + "/actor", "actor"));
  ASSERT_TRUE(learner && actor);
  auto sub = actor->CreateSubscriber("weights", QosKind::kLatestState, 4).value();
  auto pub = learner->CreatePublisher("weights", QosKind::kLatestState).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1 && sub->NumMatched() == 1; }, 30));

  const std::string other = run.substr(0, run.rfind('.')) + ".beef";
  const StatusOr<std::unique_ptr<DdsBus>> stranger =
      DdsBus::Create(Options(other, DdsTransport::kShm, bound, "actor"));
  ASSERT_FALSE(stranger.ok());
  EXPECT_EQ(stranger.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(stranger.status().message().find("is for run '" + run + "', this process is of run '" +
                                             other + "'"),
            std::string::npos)
      << stranger.status().message();
  ASSERT_TRUE(WriteFileAtomic(bound + "/actor/run.txt", "two\nlines\n").ok());
  EXPECT_EQ(SecurityRunOf(bound + "/actor").status().code(), StatusCode::kDataLoss);
}

// Messages a rogue read into the run's actor, by who wrote them.
struct RogueResult {
  size_t learner = 0, rogue = 0;
};

// A rogue process that holds the actor's certificate and key (a compromised actor node)
// and writes the weights topic with plain Fast DDS, none of rgmt's checks, under a
// permissions document that lets the actor publish weights, signed (with the governance) by
// the CA of `signer` (its ca.pem and CaKeyPath(signer)). The run's learner publishes 30
// weights meanwhile; returns what the run's actor read.
RogueResult RunRogue(const rgmt::testing::TempDir& tmp, const std::string& run_dir,
                     const std::string& signer, const std::string& name) {
  RogueResult result;
  const std::string rogue = tmp.File(name);
  std::filesystem::create_directories(rogue);
  for (const char* f : {"cert.pem", "key.pem", "ca.pem"}) {
    std::filesystem::copy_file(run_dir + "/actor/" + f, rogue + "/" + f);
  }
  std::filesystem::copy_file(signer + "/governance.p7s", rogue + "/governance.p7s");
  const auto unit = [](const std::string& dir) {
    const std::string subject = IdentityCaSubject(dir).value();
    return subject.substr(subject.find("OU=") + 3, 12);
  };
  std::string xml = ReadFile(signer + "/permissions.xml").value();
  const auto replace = [&](const std::string& from, const std::string& to) {
    const size_t at = xml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) xml.replace(at, from.size(), to);
  };
  replace("CN=actor,OU=" + unit(signer), "CN=nobody,OU=" + unit(signer));
  replace("CN=learner,OU=" + unit(signer), "CN=actor,OU=" + unit(run_dir));  // learner's grant
  EXPECT_TRUE(WriteFileAtomic(rogue + "/permissions.xml", xml).ok());
  const std::string sign = "openssl smime -sign -text -in " + rogue + "/permissions.xml -out " +
                           rogue + "/permissions.p7s -signer " + signer + "/ca.pem -inkey " +
                           CaKeyPath(signer) + " 2>&1";
  EXPECT_EQ(std::system(sign.c_str()), 0) << sign;

  const std::string run = testing::UniqueRunId(name);
  auto learner = NewBus(Options(run, DdsTransport::kShm, run_dir, "learner"));
  auto actor = NewBus(Options(run, DdsTransport::kShm, run_dir, "actor"));
  if (!learner || !actor) return result;
  auto sub = actor->CreateSubscriber("weights", QosKind::kStream, 64).value();
  auto pub = learner->CreatePublisher("weights", QosKind::kStream).value();

  // The rogue: DdsBus's participant QoS on the forged folder, the signer as permissions CA.
  const DdsBusOptions ro = Options(run, DdsTransport::kShm, rogue, "actor");
  dds::DomainParticipantQos pq;
  EXPECT_TRUE(MakeParticipantQos(ro, &pq).ok());
  for (auto& p : pq.properties().properties()) {
    if (p.name() == "dds.sec.access.builtin.Access-Permissions.permissions_ca")
      p.value() = "file://" + signer + "/ca.pem";
  }
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipant* participant = factory->create_participant(ro.domain_id, pq);
  EXPECT_NE(participant, nullptr) << "the rogue's own Fast DDS refused its forged folder";
  if (participant == nullptr) return result;
  dds::TypeSupport type(new BytesType(ro.max_message_bytes));
  EXPECT_EQ(type.register_type(participant), ReturnCode_t::RETCODE_OK);
  dds::Topic* topic = participant->create_topic(FullTopicName(run, "weights"), type.get_type_name(),
                                                dds::TopicQos());
  dds::Publisher* publisher = participant->create_publisher(dds::PublisherQos());
  dds::DataWriter* writer =
      topic == nullptr || publisher == nullptr
          ? nullptr
          : publisher->create_datawriter(topic, MakeWriterQos(QosKind::kStream, ro));
  EXPECT_NE(writer, nullptr) << "its forged permissions let the actor write weights locally";
  if (writer != nullptr &&
      WaitUntil([&] { return pub->NumMatched() >= 1 && sub->NumMatched() >= 1; }, 30)) {
    std::atomic<bool> done{false};
    std::thread writes([&] {
      for (uint64_t seq = 1000; !done.load(); ++seq) {
        const std::string m = testing::PatternMessage(seq, 256);
        BytesSample sample;
        sample.out = m;
        (void)writer->write(&sample);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
    const auto take = [&] {
      for (const std::string& m : sub->TakeAll()) {
        uint64_t s = 0;
        EXPECT_TRUE(testing::CheckPattern(m, &s));
        ++(s < 1000 ? result.learner : result.rogue);
      }
    };
    for (uint64_t seq = 1; seq <= 30; ++seq) {
      EXPECT_TRUE(pub->Publish(testing::PatternMessage(seq, 256), Duration(10)).ok());
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      take();
    }
    WaitUntil(
        [&] {
          take();
          return result.learner >= 30;
        },
        30);
    done.store(true);
    writes.join();
    take();
  }
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return result;
}

// With a CA of its own (it has no key of the run's CA: `rgmt security init` keeps that
// outside the folder) the rogue's own Fast DDS accepts its forged permissions and creates the
// writer, but the run's participants verify permissions against the run's CA and read none
// of it, while the learner's weights arrive. With the run CA's key (what a folder that held
// ca.key gave every node) the same rogue's weights are read: the test sees a delivery.
TEST_F(SecurityTest, ARogueHolderOfTheActorsCertificateCannotWriteWeights) {
  const RogueResult own_ca = RunRogue(tmp_, dir_, other_ca_, "rogue");
  EXPECT_EQ(own_ca.learner, 30u);
  EXPECT_EQ(own_ca.rogue, 0u) << "a rogue message was read";
  const RogueResult run_ca = RunRogue(tmp_, dir_, dir_, "rogue_with_ca_key");
  EXPECT_EQ(run_ca.learner, 30u);
  EXPECT_GT(run_ca.rogue, 0u) << "with the run CA's key the rogue is a legitimate writer";
}

// The signed permissions grant each role exactly the rows of kRunTopics it publishes.
TEST_F(SecurityTest, ThePermissionsGrantEachRoleTheTopicsOfTheTable) {
  const std::string permissions = ReadFile(dir_ + "/permissions.xml").value();
  size_t granted_rows = 0;
  for (const std::string& role : SecurityRoles()) {
    const size_t grant = permissions.find("<grant name=\"" + role + "\">");
    ASSERT_NE(grant, std::string::npos) << role;
    const size_t begin = permissions.find("<publish><topics>", grant);
    const size_t end = permissions.find("</topics></publish>", begin);
    ASSERT_LT(end, permissions.find("</grant>", grant)) << role;
    std::string expected;
    const uint8_t bit = static_cast<uint8_t>(
        1u << (std::find(SecurityRoles().begin(), SecurityRoles().end(), role) -
               SecurityRoles().begin()));
    for (const TopicSpec& t : kRunTopics) {
      if (t.publishers & bit) {
        expected += "<topic>rgmt/*/" + std::string(t.name) + "</topic>";
        ++granted_rows;
      }
    }
    EXPECT_EQ(permissions.substr(begin + 17, end - begin - 17), expected) << role;
    std::string from_roles;
    const std::vector<std::string> topics = RolePublishTopics(role).value();
    for (const std::string& t : topics) from_roles += "<topic>rgmt/*/" + t + "</topic>";
    EXPECT_EQ(from_roles, expected) << role;
  }
  // Every row has one publishing role.
  EXPECT_EQ(granted_rows, std::size(kRunTopics));
  EXPECT_EQ(RolePublishTopics("root").status().code(), StatusCode::kInvalidArgument);
}

TEST_F(SecurityTest, EachRolePublishesOnlyItsOwnTopics) {
  const std::string run = testing::UniqueRunId("roles");
  auto actor = NewBus(Options(run, DdsTransport::kShm, dir_, "actor"));
  ASSERT_TRUE(actor);
  const auto weights = actor->CreatePublisher("weights", QosKind::kLatestState);
  EXPECT_EQ(weights.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(weights.status().message().find("actor role may not publish"), std::string::npos);
  EXPECT_TRUE(actor->CreatePublisher("trajectories", QosKind::kStream).ok());
  EXPECT_TRUE(actor->CreateSubscriber("weights", QosKind::kLatestState, 1).ok());
  auto deploy = NewBus(Options(run, DdsTransport::kShm, dir_, "deploy"));
  ASSERT_TRUE(deploy);
  EXPECT_FALSE(deploy->CreatePublisher("control", QosKind::kLatestState).ok());
  EXPECT_TRUE(deploy->CreatePublisher("mocap", QosKind::kStream).ok());
}

// The learner's weights reach a secured actor; an open participant and one with another
// CA's learner certificate publish on the same topic all along, and none of theirs is read.
TEST_F(SecurityTest, SecuredParticipantsTalkAndStrangersAreRefusedAndCounted) {
  const std::string run = testing::UniqueRunId("strangers");
  auto learner = NewBus(Options(run, DdsTransport::kShm, dir_, "learner"));
  auto actor = NewBus(Options(run, DdsTransport::kShm, dir_, "actor"));
  auto open = NewBus(Options(run, DdsTransport::kShm, "", ""));
  auto foreign = NewBus(Options(run, DdsTransport::kShm, other_ca_, "learner"));
  ASSERT_TRUE(learner && actor && open && foreign);
  auto sub = actor->CreateSubscriber("weights", QosKind::kStream, 64).value();
  auto pub = learner->CreatePublisher("weights", QosKind::kStream).value();
  auto open_pub = open->CreatePublisher("weights", QosKind::kStream).value();
  auto foreign_pub = foreign->CreatePublisher("weights", QosKind::kStream).value();
  auto open_sub = open->CreateSubscriber("weights", QosKind::kStream, 64).value();
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1 && sub->NumMatched() == 1; }, 30));
  std::atomic<bool> done{false};
  std::thread strangers([&] {
    for (uint64_t seq = 1000; !done.load(); ++seq) {
      (void)open_pub->Publish(testing::PatternMessage(seq, 256), Duration(0));
      (void)foreign_pub->Publish(testing::PatternMessage(seq + 500000, 256), Duration(0));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  std::vector<uint64_t> got;
  for (uint64_t seq = 1; seq <= 20; ++seq) {
    ASSERT_TRUE(pub->Publish(testing::PatternMessage(seq, 256), Duration(10)).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    for (const std::string& m : sub->TakeAll()) {
      uint64_t s = 0;
      EXPECT_TRUE(testing::CheckPattern(m, &s));
      got.push_back(s);
    }
  }
  ASSERT_TRUE(WaitUntil(
      [&] {
        for (const std::string& m : sub->TakeAll()) {
          uint64_t s = 0;
          EXPECT_TRUE(testing::CheckPattern(m, &s));
          got.push_back(s);
        }
        return got.size() >= 20 && actor->refused_participants() >= 2 &&
               learner->refused_participants() >= 2;
      },
      30))
      << got.size() << " messages, " << actor->refused_participants() << " refused";
  done.store(true);
  strangers.join();
  for (const std::string& m : sub->TakeAll()) {
    uint64_t s = 0;
    EXPECT_TRUE(testing::CheckPattern(m, &s));
    got.push_back(s);
  }
  ASSERT_EQ(got.size(), 20u) << "only the learner's 20 messages";
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], i + 1);
  // The secured learner's weights never reached the open participant either.
  EXPECT_EQ(pub->NumMatched(), 1);
  for (const std::string& m : open_sub->TakeAll()) {
    uint64_t s = 0;
    ASSERT_TRUE(testing::CheckPattern(m, &s));
    EXPECT_GE(s, 1000u) << "the open participant read a secured message";
  }
  EXPECT_EQ(actor->refused_participants(), 2u) << "each stranger counted once";
}

// Every packet on the loopback interface while `body` runs (a packet socket: root or
// CAP_NET_RAW; the test machines run as root).
class LoopbackCapture {
 public:
  LoopbackCapture() {
    fd_ = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
    if (fd_ < 0) return;
    sockaddr_ll addr{};
    addr.sll_family = AF_PACKET;
    addr.sll_protocol = htons(ETH_P_ALL);
    addr.sll_ifindex = static_cast<int>(::if_nametoindex("lo"));
    timeval tv{0, 100000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    int buf = 16 << 20;
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      ::close(fd_);
      fd_ = -1;
      return;
    }
    thread_ = std::thread([this] {
      std::vector<char> packet(1 << 17);
      while (!stop_.load()) {
        const ssize_t n = ::recv(fd_, packet.data(), packet.size(), 0);
        if (n <= 0) continue;
        std::lock_guard<std::mutex> lock(mu_);
        bytes_.append(packet.data(), static_cast<size_t>(n));
        ++packets_;
      }
    });
  }
  ~LoopbackCapture() { Stop(); }
  bool ok() const { return fd_ >= 0; }
  void Stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  std::string bytes() {
    std::lock_guard<std::mutex> lock(mu_);
    return bytes_;
  }
  int packets() {
    std::lock_guard<std::mutex> lock(mu_);
    return packets_;
  }

 private:
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex mu_;
  std::string bytes_;
  int packets_ = 0;
};

// What crosses 127.0.0.1 when a learner sends 10 messages (each 64 KiB, fragmented) to an
// actor over UDP; true if the actor got them all.
bool SendOverUdp(const std::string& run, const std::string& dir, const std::string& payload,
                 LoopbackCapture* cap) {
  auto learner = NewBus(Options(run, DdsTransport::kUdp, dir, dir.empty() ? "" : "learner"));
  auto actor = NewBus(Options(run, DdsTransport::kUdp, dir, dir.empty() ? "" : "actor"));
  if (!learner || !actor) return false;
  auto sub = actor->CreateSubscriber("weights", QosKind::kStream, 16).value();
  auto pub = learner->CreatePublisher("weights", QosKind::kStream).value();
  if (!WaitUntil([&] { return pub->NumMatched() == 1 && sub->NumMatched() == 1; }, 30))
    return false;
  int got = 0;
  for (int i = 0; i < 10; ++i) {
    if (!pub->Publish(payload, Duration(10)).ok()) return false;
    std::optional<std::string> m = sub->Take(Duration(10));
    got += m.has_value() && *m == payload ? 1 : 0;
  }
  cap->Stop();
  return got == 10;
}

TEST_F(SecurityTest, UdpTrafficOfASecuredBusCarriesNoPlaintext) {
  // A payload no encrypted stream would contain by chance.
  std::string payload;
  while (payload.size() < 65536) payload += "rgmt-plaintext-marker-0123456789;";
  const std::string marker = "rgmt-plaintext-marker-0123456789;rgmt-plaintext";
  // Control: on an open bus the capture sees the payload and the topic name (the capture works).
  const std::string open_run = testing::UniqueRunId("plainudp");
  LoopbackCapture open_cap;
  ASSERT_TRUE(open_cap.ok()) << "no packet socket on lo (needs root or CAP_NET_RAW)";
  ASSERT_TRUE(SendOverUdp(open_run, "", payload, &open_cap));
  const std::string open_bytes = open_cap.bytes();
  EXPECT_NE(open_bytes.find(marker), std::string::npos) << open_cap.packets() << " packets";
  EXPECT_NE(open_bytes.find("rgmt/" + open_run + "/weights"), std::string::npos);

  const std::string run = testing::UniqueRunId("secudp");
  LoopbackCapture cap;
  ASSERT_TRUE(cap.ok());
  ASSERT_TRUE(SendOverUdp(run, dir_, payload, &cap));
  const std::string bytes = cap.bytes();
  EXPECT_GT(bytes.size(), 10 * payload.size())
      << "the secured messages crossed the loopback interface";
  EXPECT_EQ(bytes.find("rgmt-plaintext-marker"), std::string::npos) << "payload in plaintext";
  EXPECT_EQ(bytes.find("rgmt/" + run + "/weights"), std::string::npos)
      << "topic name in plaintext (discovery)";
  EXPECT_EQ(bytes.find(run), std::string::npos) << "the run id in plaintext (a header, a name)";
  EXPECT_NE(open_bytes.find(open_run), std::string::npos);
}

}  // namespace
}  // namespace rgmt::bus
