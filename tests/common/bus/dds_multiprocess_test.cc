// DdsBus between processes: this test and its helper bus_test_peer (RGMT_BUS_PEER), over
// shared memory and over UDP with a Fast DDS Discovery Server on 127.0.0.1, on a test-only
// domain of its own (TestDomainId). Every child is SIGKILLed with its test at the latest, and the
// shared-memory files the children leave are removed.
#include <fcntl.h>
#include <google/protobuf/wrappers.pb.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <thread>

#include "common/bus/dds_bus.h"
#include "common/bus/dds_qos.h"
#include "common/bus/shm_cleanup.h"
#include "common/bus/typed.h"
#include "tests/common/bus/bus_test_util.h"

namespace rgmt::bus {
namespace {

using testing::CheckPattern;
using testing::ChildProcess;
using testing::PatternMessage;

constexpr double kSlow = 60;  // s: generous waits for a loaded 2-core machine

bool WaitUntil(const std::function<bool()>& done, double timeout_s) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(Duration(timeout_s));
  while (!done()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

std::set<pid_t>& ChildPids() {
  static std::set<pid_t> pids;
  return pids;
}

class DdsMultiProcessTest : public ::testing::Test {
 protected:
  void SetUp() override { run_ = testing::UniqueRunId("mp"); }

  DdsBusOptions Options(const std::string& run_id) const {
    DdsBusOptions o;
    o.run_id = run_id;
    o.domain_id = testing::TestDomainId();
    o.shm_segment_bytes = size_t{16} << 20;
    o.max_message_bytes = size_t{6} << 20;
    return o;
  }

  std::unique_ptr<DdsBus> NewBus(const DdsBusOptions& o) {
    StatusOr<std::unique_ptr<DdsBus>> bus = DdsBus::Create(o);
    EXPECT_TRUE(bus.ok()) << bus.status().ToString();
    return bus.ok() ? std::move(bus).value() : nullptr;
  }

  // Starts bus_test_peer with the common flags plus `flags`.
  std::unique_ptr<ChildProcess> Peer(const std::vector<std::string>& flags,
                                     const std::string& run_id = "") {
    std::vector<std::string> argv = {RGMT_BUS_PEER,
                                     "--domain=" + std::to_string(testing::TestDomainId()),
                                     "--run=" + (run_id.empty() ? run_ : run_id)};
    argv.insert(argv.end(), flags.begin(), flags.end());
    auto child = std::make_unique<ChildProcess>();
    EXPECT_TRUE(child->Start(argv));
    ChildPids().insert(child->pid());
    return child;
  }

  std::string run_;
};

TEST_F(DdsMultiProcessTest, FourMiBMessageArrivesIntact) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto pub = bus->CreatePublisher("chunks", QosKind::kStream).value();
  const size_t size = size_t{4} << 20;
  auto peer = Peer({"--mode=sub", "--topic=chunks", "--count=2", "--size=" + std::to_string(size)});
  ASSERT_TRUE(peer->WaitForLine("READY", kSlow));
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1; }, kSlow));
  ASSERT_TRUE(pub->Publish(PatternMessage(0, size), Duration(kSlow)).ok());
  ASSERT_TRUE(pub->Publish(PatternMessage(1, size), Duration(kSlow)).ok());
  std::optional<std::string> report = peer->WaitForLine("RECEIVED", kSlow);
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(*report, "RECEIVED n=2 bad=0 in_order=1 last_seq=1");
  EXPECT_EQ(peer->Wait(kSlow), 0);
}

TEST_F(DdsMultiProcessTest, LatestStateLateJoinerReceivesLastValue) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto pub = bus->CreatePublisher("weights", QosKind::kLatestState).value();
  for (int v = 0; v <= 5; ++v)
    ASSERT_TRUE(pub->Publish(PatternMessage(v, 100000), Duration(1)).ok());
  auto peer = Peer({"--mode=sub", "--qos=latest", "--topic=weights", "--count=1", "--size=100000"});
  std::optional<std::string> report = peer->WaitForLine("RECEIVED", kSlow);
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(*report, "RECEIVED n=1 bad=0 in_order=1 last_seq=5");
  EXPECT_EQ(peer->Wait(kSlow), 0);
}

TEST_F(DdsMultiProcessTest, StreamKeepsOrderAndLosesNothing) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto sub = bus->CreateSubscriber("chunks", QosKind::kStream, 2).value();
  constexpr int kN = 500;
  auto peer =
      Peer({"--mode=pub", "--topic=chunks", "--count=" + std::to_string(kN), "--size=20000"});
  for (int i = 0; i < kN; ++i) {
    std::optional<std::string> m = sub->Take(Duration(kSlow));
    ASSERT_TRUE(m.has_value()) << "message " << i;
    uint64_t seq = 0;
    ASSERT_TRUE(CheckPattern(*m, &seq));
    ASSERT_EQ(seq, static_cast<uint64_t>(i));
    if (i % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));  // slow reader
  }
  ASSERT_EQ(peer->WaitForLine("PUBLISHED", kSlow).value_or(""), "PUBLISHED n=500 timed_out=0");
  EXPECT_EQ(peer->Wait(kSlow), 0);
  EXPECT_EQ(sub->counters().received, static_cast<uint64_t>(kN));
  EXPECT_EQ(sub->counters().dropped, 0u);
}

TEST_F(DdsMultiProcessTest, MalformedPayloadIsRefusedAndCounted) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto sub =
      TypedSubscriber<google::protobuf::BytesValue>::Create(*bus, "typed", QosKind::kStream, 4)
          .value();
  // the peer's patterned message starts with seq 0: a zero tag, never a valid protobuf
  auto peer = Peer({"--mode=pub", "--topic=typed", "--count=1", "--size=64"});
  ASSERT_EQ(peer->WaitForLine("PUBLISHED", kSlow).value_or(""), "PUBLISHED n=1 timed_out=0");
  EXPECT_FALSE(sub->Take(Duration(0.5)).has_value());
  EXPECT_TRUE(WaitUntil([&] { return sub->counters().rejected == 1; }, kSlow));
  EXPECT_EQ(sub->counters().received, 1u);
  EXPECT_EQ(peer->Wait(kSlow), 0);
}

TEST_F(DdsMultiProcessTest, OtherRunIdIsNotReceived) {
  const std::string other = testing::UniqueRunId("other");
  auto bus = NewBus(Options(run_));
  auto other_bus = NewBus(Options(other));
  ASSERT_TRUE(bus && other_bus);
  auto sub = bus->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto control = other_bus->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  auto peer = Peer({"--mode=pub", "--qos=latest", "--topic=weights", "--linger=1"}, other);
  // the other run's subscriber gets it, ours never matches
  std::optional<std::string> got = control->Take(Duration(kSlow));
  ASSERT_TRUE(got.has_value());
  EXPECT_FALSE(sub->Take(Duration(1)).has_value());
  EXPECT_EQ(sub->NumMatched(), 0);
  EXPECT_EQ(sub->counters().received, 0u);
}

// The peer holds its reader and is SIGKILLed; its lease (30 s) outlasts the test, so only our
// bounded wait can free the writer: Publish must come back with kDeadlineExceeded.
TEST_F(DdsMultiProcessTest, KilledReaderDoesNotBlockWriterBeyondTheBoundedWait) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto pub = bus->CreatePublisher("chunks", QosKind::kStream).value();
  auto peer = Peer({"--mode=hold", "--topic=chunks", "--lease=30"});
  ASSERT_TRUE(peer->WaitForLine("MATCHED", kSlow));
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1; }, kSlow));
  peer->Kill();
  Status last;
  for (int i = 0; i < 50 && last.code() != StatusCode::kDeadlineExceeded; ++i) {
    const auto start = Clock::now();
    last = pub->Publish(PatternMessage(i, 1000), Duration(0.3));
    const double took = Duration(Clock::now() - start).count();
    EXPECT_LT(took, 20.0) << "Publish " << i << " blocked " << took << " s";  // vs the 30 s lease
    ASSERT_TRUE(last.ok() || last.code() == StatusCode::kDeadlineExceeded) << last.ToString();
  }
  EXPECT_EQ(last.code(), StatusCode::kDeadlineExceeded);
  EXPECT_GE(pub->counters().timed_out, 1u);
  EXPECT_EQ(pub->NumMatched(), 1);  // still believed alive: its lease has not expired
}

// With the default short lease (2 s) the dead reader is dropped and publishing resumes.
TEST_F(DdsMultiProcessTest, KilledReaderIsForgottenAfterItsLease) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto pub = bus->CreatePublisher("chunks", QosKind::kStream).value();
  auto peer = Peer({"--mode=hold", "--topic=chunks", "--lease=2"});
  ASSERT_TRUE(peer->WaitForLine("MATCHED", kSlow));
  ASSERT_TRUE(WaitUntil([&] { return pub->NumMatched() == 1; }, kSlow));
  peer->Kill();
  int ok_after_unmatch = 0;
  const auto deadline = Clock::now() + std::chrono::seconds(25);
  while (ok_after_unmatch < 20 && Clock::now() < deadline) {
    const Status s = pub->Publish(PatternMessage(1, 1000), Duration(0.2));
    ASSERT_TRUE(s.ok() || s.code() == StatusCode::kDeadlineExceeded) << s.ToString();
    if (s.ok() && pub->NumMatched() == 0) ++ok_after_unmatch;
  }
  EXPECT_EQ(pub->NumMatched(), 0);
  EXPECT_EQ(ok_after_unmatch, 20);
}

// Fast DDS 2.9.1 holds the shared lock of a domain's SHM discovery port only in the
// participant that created the port, and deletes a port whose lock is free when it opens it.
// With every participant holding it (ShmDiscoveryLock), a SIGKILL of the creator leaves the
// lock held while others live: a newcomer keeps their port and is heard.
TEST_F(DdsMultiProcessTest, AKilledCreatorOfTheDiscoveryPortLeavesItLockedForTheLiving) {
  auto creator = Peer({"--mode=hold", "--qos=latest", "--topic=state"});
  ASSERT_TRUE(creator->WaitForLine("READY", kSlow));  // its participant made the discovery port
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto pub = bus->CreatePublisher("state", QosKind::kLatestState).value();
  auto sub = bus->CreateSubscriber("news", QosKind::kLatestState, 1).value();
  ASSERT_TRUE(creator->WaitForLine("MATCHED", kSlow));
  const std::string lock = ShmDiscoveryLockPath(testing::TestDomainId(), "/dev/shm");
  creator->Kill();
  const int fd = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0) << lock << " is gone after the creator's SIGKILL";
  const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);
  EXPECT_FALSE(free) << lock
                     << " is free while this participant lives: a newcomer would delete the port";
  auto newcomer =
      Peer({"--mode=pub", "--qos=latest", "--topic=news", "--count=1", "--size=100", "--linger=1"});
  std::optional<std::string> got = sub->Take(Duration(kSlow));
  ASSERT_TRUE(got.has_value()) << "the newcomer after the kill was not heard";
  uint64_t seq = 1;
  EXPECT_TRUE(CheckPattern(*got, &seq));
  EXPECT_EQ(seq, 0u);
}

// Fast DDS 2.9.1 has one SHM discovery port per domain: a ring every participant listens on.
// After a few SIGKILLs of its listeners it can stop carrying anything (docs/bus.md, traps:
// a regenerated listener keeps its old status slot, so a later death goes unseen and the
// ring fills). Here it is made deaf at once: its file is unlinked, so the participant
// already there listens on a segment no newcomer finds. The newcomer must still find it,
// by unicast to its metatraffic port.
TEST_F(DdsMultiProcessTest, ANewcomerFindsTheParticipantsThereWhenTheDiscoveryPortIsDeaf) {
  auto bus = NewBus(Options(run_));
  ASSERT_TRUE(bus);
  auto sub = bus->CreateSubscriber("news", QosKind::kLatestState, 1).value();
  const std::string port =
      "/dev/shm/fastrtps_port" + std::to_string(7400 + 250 * testing::TestDomainId());
  ASSERT_EQ(::unlink(port.c_str()), 0) << port << ": " << std::strerror(errno);
  auto newcomer =
      Peer({"--mode=pub", "--qos=latest", "--topic=news", "--count=1", "--size=100", "--linger=1"});
  std::optional<std::string> got = sub->Take(Duration(kSlow));
  ASSERT_TRUE(got.has_value()) << "the newcomer did not find the participant already there";
  uint64_t seq = 1;
  EXPECT_TRUE(CheckPattern(*got, &seq));
  EXPECT_EQ(seq, 0u);
}

TEST_F(DdsMultiProcessTest, UdpWithDiscoveryServerDelivers) {
  const int port = testing::FreeUdpPort();
  ASSERT_GT(port, 0);
  ChildProcess server;
  ASSERT_TRUE(server.Start({"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p",
                            std::to_string(port)}));
  ChildPids().insert(server.pid());
  ASSERT_TRUE(server.WaitForLine("### Server is running", kSlow));
  const std::string address = "127.0.0.1:" + std::to_string(port);
  DdsBusOptions o = Options(run_);
  o.transport = DdsTransport::kUdp;
  o.discovery_server = address;
  o.localhost_only = true;
  auto bus = NewBus(o);
  ASSERT_TRUE(bus);
  auto sub = bus->CreateSubscriber("chunks", QosKind::kStream, 4).value();
  auto latest = bus->CreateSubscriber("weights", QosKind::kLatestState, 1).value();
  // 1 MiB messages: fragmented into 64 KB datagrams and reassembled
  constexpr int kN = 20;
  auto peer = Peer({"--mode=pub", "--transport=udp", "--server=" + address, "--topic=chunks",
                    "--count=" + std::to_string(kN), "--size=1048576"});
  for (int i = 0; i < kN; ++i) {
    std::optional<std::string> m = sub->Take(Duration(kSlow));
    ASSERT_TRUE(m.has_value()) << "message " << i;
    uint64_t seq = 0;
    ASSERT_TRUE(CheckPattern(*m, &seq));
    ASSERT_EQ(seq, static_cast<uint64_t>(i));
  }
  EXPECT_EQ(peer->WaitForLine("PUBLISHED", kSlow).value_or(""), "PUBLISHED n=20 timed_out=0");
  EXPECT_EQ(peer->Wait(kSlow), 0);
  auto latest_peer = Peer({"--mode=pub", "--transport=udp", "--server=" + address, "--qos=latest",
                           "--topic=weights", "--size=1000", "--linger=1"});
  std::optional<std::string> w = latest->Take(Duration(kSlow));
  ASSERT_TRUE(w.has_value());
  uint64_t seq = 1;
  EXPECT_TRUE(CheckPattern(*w, &seq));
  EXPECT_EQ(seq, 0u);
  latest_peer->Kill();
  server.Kill();
}

std::vector<std::string> ShmFiles() {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) {
    names.push_back(e.path().filename().string());
  }
  return names;
}

// Files process `pid` ("self") has mapped under /dev/shm and that still have a name there
// (not "(deleted)": Fast DDS replaces a port whose listener died, and a process keeps the
// old one mapped until it lets go of it).
std::set<std::string> MappedShmFiles(const std::string& pid) {
  std::set<std::string> names;
  std::ifstream maps("/proc/" + pid + "/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const size_t at = line.find("/dev/shm/");
    if (at == std::string::npos ||
        (line.size() - at > 10 && line.compare(line.size() - 10, 10, " (deleted)") == 0))
      continue;
    names.insert(line.substr(at + 9));
  }
  return names;
}

TEST_F(DdsMultiProcessTest, CleanupRemovesAKilledProcessFilesOnly) {
  auto bus = NewBus(Options(run_));  // our own files: in use, must survive
  ASSERT_TRUE(bus);
  auto sub = bus->CreateSubscriber("ds", QosKind::kStream, 1).value();
  auto peer = Peer({"--mode=datasharing", "--data_sharing=1", "--topic=ds"});
  ASSERT_TRUE(peer->WaitForLine("READY", kSlow));
  const uint16_t pid16 = static_cast<uint16_t>(peer->pid() & 0xffff);
  std::vector<std::string> peer_files;
  for (const std::string& name : ShmFiles()) {
    if (ShmFileCreatorPid16(name) == pid16) peer_files.push_back(name);
  }
  ASSERT_FALSE(peer_files.empty()) << "the peer made no fast_datasharing_ file";
  const std::set<std::string> peer_mapped = MappedShmFiles(std::to_string(peer->pid()));
  // alive: nothing of it may go
  ShmCleanupOptions o;
  o.min_age_s = 0;
  o.only_pids = {peer->pid()};
  StatusOr<ShmCleanupReport> alive = RemoveLeftoverShmFiles(o);
  ASSERT_TRUE(alive.ok());
  EXPECT_TRUE(alive->removed.empty());
  peer->Kill();
  // Clean up once our reader has noticed the death (lease expiry unmatches the writer):
  // removing a data-sharing pool a live reader is still releasing is a race inside Fast DDS
  // (a rare segfault seen in CI), and the launcher, too, cleans only after its children died.
  for (int i = 0; i < 500 && sub->NumMatched() > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(sub->NumMatched(), 0) << "the killed writer was never unmatched";
  const std::set<std::string> own = MappedShmFiles("self");
  ASSERT_FALSE(own.empty());
  StatusOr<ShmCleanupReport> dead = RemoveLeftoverShmFiles(o);
  ASSERT_TRUE(dead.ok());
  const std::set<std::string> removed(dead->removed.begin(), dead->removed.end());
  for (const std::string& name : peer_files) EXPECT_EQ(removed.count(name), 1u) << name;
  // the general sweep takes what no live process uses, never what we use
  ShmCleanupOptions sweep;
  sweep.min_age_s = 0;
  ASSERT_TRUE(RemoveLeftoverShmFiles(sweep).ok());
  for (const std::string& name : own) {
    EXPECT_TRUE(std::filesystem::exists("/dev/shm/" + name)) << name << " was in use";
  }
  // what only the dead peer had mapped (its segment, its own ports) is gone
  for (const std::string& name : peer_mapped) {
    // Port segments and their mutexes ("fastrtps_port*", "sem.fastrtps_port*_mutex") are
    // shared by every participant of the domain on this machine: not the peer's alone.
    if (own.count(name) == 0 && name.find("fastrtps_port") == std::string::npos) {
      EXPECT_FALSE(std::filesystem::exists("/dev/shm/" + name)) << name << " was left";
    }
  }
  EXPECT_EQ(ShmFileCreatorPid16("fast_datasharing_01.0f.78.fd.6a.34.65.a4.00.00.00.00_0.0.1.3"),
            std::optional<uint16_t>(0x346a));
  EXPECT_FALSE(ShmFileCreatorPid16("fastrtps_port7411").has_value());
}

// Removes what the children left in /dev/shm once every test is done.
class ShmCleanupEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    ShmCleanupOptions o;
    o.min_age_s = 0;
    o.only_pids.assign(ChildPids().begin(), ChildPids().end());
    o.only_pids.push_back(::getpid());
    (void)RemoveLeftoverShmFiles(o);  // data-sharing pools, by pid
    // segments and ports no live process uses or locks, once past the creation race
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));
    ShmCleanupOptions sweep;
    sweep.min_age_s = 1.0;
    (void)RemoveLeftoverShmFiles(sweep);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new ShmCleanupEnvironment);

}  // namespace
}  // namespace rgmt::bus
