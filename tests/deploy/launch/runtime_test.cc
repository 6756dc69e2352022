// Process-level tests of the distributed runtime: the real rgmt / rgmt-coordinator /
// rgmt-learner / rgmt-actor binaries over Fast DDS shared memory, on a DDS domain of this
// test process, each run with its own run id. Every child is in its own process group,
// killed with it when the test ends (and by the kernel if the test dies).
#include <signal.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>

#include "common/bus/make_bus.h"
#include "common/bus/security.h"
#include "common/bus/shm_cleanup.h"
#include "common/bus/typed.h"
#include "common/config/config.h"
#include "common/metrics_log/csv_logger.h"
#include "common/nn/weights_io.h"
#include "common/protocol/protocol.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "deploy/launch/trainer.h"
#include "learner/learner_ranks.h"
#include "tests/common/bus/bus_test_util.h"
#include "tests/testing/testing.h"

namespace rgmt::deploy {
namespace {

using bus::testing::ChildProcess;

const std::string kConfig = std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto";

// Small and quick: 4 envs per actor, horizon 8, fast liveness.
std::vector<std::string> Sets(const std::string& run_id) {
  return {"run_id=" + run_id,
          "runtime.bus.dds_domain_id=" + std::to_string(bus::testing::TestDomainId()),
          "runtime.bus.transport=SHM",
          "runtime.envs_per_actor=4",
          "ppo.horizon=8",
          "runtime.threads=1",
          "runtime.timing.heartbeat_period_s=0.25",
          "runtime.timing.actor_timeout_s=2",
          "runtime.timing.sampling_publish_period_s=0.25",
          "runtime.checkpoint_every=2"};
}

std::vector<std::string> Command(const std::string& binary, const std::string& run_id,
                                 const std::vector<std::string>& args) {
  // `rgmt train`: the subcommand comes first.
  std::vector<std::string> argv = {testing::BinPath(binary)};
  if (binary == "rgmt") argv.push_back("train");
  argv.insert(argv.end(), {"--config", kConfig});
  for (const std::string& s : Sets(run_id)) argv.insert(argv.end(), {"--set", s});
  argv.insert(argv.end(), args.begin(), args.end());
  return argv;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Polls `pred` on a read-only handle of RUN/run.db until it holds or `timeout_s` passes.
bool WaitForDb(const std::string& db_path, double timeout_s,
               const std::function<bool(store::RunDb&)>& pred) {
  const double deadline = Now() + timeout_s;
  std::unique_ptr<store::RunDb> db;
  while (Now() < deadline) {
    if (!db && std::filesystem::exists(db_path)) {
      if (auto d = store::RunDb::Open(db_path, store::Mode::kReadOnly); d.ok()) db = std::move(*d);
    }
    if (db && pred(*db)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

int64_t LastIteration(store::RunDb& db) {
  auto last = db.LastIteration();
  return last.ok() && last->has_value() ? (**last).iteration : 0;
}

std::optional<store::ActorRow> ActorRow(store::RunDb& db, int id) {
  auto actors = db.ListActors();
  if (!actors.ok()) return std::nullopt;
  for (const store::ActorRow& a : *actors) {
    if (a.actor_id == std::to_string(id)) return a;
  }
  return std::nullopt;
}

Eigen::VectorXf ActorParams(const std::string& checkpoint) {
  StatusOr<nn::WeightsFile> f = nn::ReadWeightsFile(checkpoint);
  EXPECT_TRUE(f.ok()) << f.status().message();
  if (!f.ok() || f->FindBlock("actor") == nullptr) return {};
  return f->FindBlock("actor")->data;
}

// The actor parameters of the two runs' latest checkpoints are equal, bit for bit.
void ExpectSameLatestActor(const testing::TempDir& a_dir, const testing::TempDir& b_dir,
                           const std::string& what) {
  const Eigen::VectorXf a = ActorParams(a_dir.File("checkpoints/latest.rgmtw"));
  const Eigen::VectorXf b = ActorParams(b_dir.File("checkpoints/latest.rgmtw"));
  ASSERT_GT(a.size(), 0);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0f) << what << ": the weights differ";
}

// The processes whose parent is `parent`, with the basename of their argv[0].
std::vector<std::pair<pid_t, std::string>> ChildrenOf(pid_t parent) {
  std::vector<std::pair<pid_t, std::string>> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || !std::isdigit(static_cast<unsigned char>(name[0]))) continue;
    StatusOr<std::string> stat = ReadFile(e.path().string() + "/stat");
    if (!stat.ok()) continue;
    const size_t close = stat->rfind(')');
    if (close == std::string::npos) continue;
    int ppid = -1;
    char state = 0;
    if (std::sscanf(stat->c_str() + close + 1, " %c %d", &state, &ppid) != 2 || ppid != parent ||
        state == 'Z')
      continue;
    StatusOr<std::string> cmdline = ReadFile(e.path().string() + "/cmdline");
    if (!cmdline.ok() || cmdline->empty()) continue;
    const std::string argv0 = cmdline->substr(0, cmdline->find('\0'));
    out.emplace_back(static_cast<pid_t>(std::stoi(name)),
                     std::filesystem::path(argv0).filename().string());
  }
  return out;
}

// Actor 0's row once the run in `dir` has made 2 updates and the actor has its pid; nullopt
// after 120 s without.
std::optional<store::ActorRow> WaitForUpdatesAndActor0(const testing::TempDir& dir) {
  std::optional<store::ActorRow> actor;
  const bool ok = WaitForDb(dir.File("run.db"), 120, [&](store::RunDb& db) {
    actor = ActorRow(db, 0);
    return LastIteration(db) >= 2 && actor.has_value() && actor->pid > 0;
  });
  return ok ? actor : std::nullopt;
}

// Every RUN/logs/*.log, for a failure message.
std::string RunLogs(const testing::TempDir& dir) {
  std::string all;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir.File("logs"), ec)) {
    const StatusOr<std::string> text = ReadFile(e.path().string());
    all += "\n== " + e.path().filename().string() + "\n" +
           (text.ok() ? *text : text.status().message());
  }
  return all;
}

// The reference: `updates` updates of `config` by the in-process trainer into `dir`.
bool TrainAlone(const config::RunConfig& config, const testing::TempDir& dir, int updates) {
  TrainOptions o;
  o.config = config;
  o.run_dir = dir.path();
  o.iterations = updates;
  const Status s = TrainInProcess(o);
  EXPECT_TRUE(s.ok()) << s.message();
  return s.ok();
}

// Actor 7 on `run`'s bus, host "silent-host": a heartbeat (COLLECTING) every 200 ms and
// never a chunk, from construction until Stop() or destruction.
class SilentActor {
 public:
  explicit SilentActor(const std::string& run)
      : bus_(
            bus::MakeBus(config::LoadRunConfig(kConfig, Sets(run)).value().runtime(), run).value()),
        heartbeats_(protocol::MakePublisher(*bus_, protocol::kHeartbeats).value()),
        thread_([this, run] {
          protocol::HeaderStamper stamper(run, "actor-7");
          while (!done_.load()) {
            wire::Heartbeat h;
            stamper.Stamp(protocol::kHeartbeats, h.mutable_header());
            h.set_actor_id(7);
            h.set_host("silent-host");
            h.set_state(wire::Heartbeat::COLLECTING);
            (void)heartbeats_->Publish(h, bus::Duration(0.1));
            std::this_thread::sleep_for(std::chrono::milliseconds(200));
          }
        }) {}
  ~SilentActor() { Stop(); }
  void Stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::unique_ptr<bus::Bus> bus_;
  std::unique_ptr<bus::TypedPublisher<wire::Heartbeat>> heartbeats_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

class RuntimeTest : public ::testing::Test {
 protected:
  void TearDown() override {
    // Segments our killed children left (their lock files are free once they are dead).
    bus::ShmCleanupOptions o;
    o.name_prefix = "fastrtps_";
    (void)bus::RemoveLeftoverShmFiles(o);
  }
};

// `rgmt train` with 2 actors completes K updates; the database holds bins, iterations and
// both actors; no child outlives the launcher.
TEST_F(RuntimeTest, LauncherRunsCoordinatorLearnerAndTwoActorsToKUpdates) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("launch");
  ChildProcess train;
  ASSERT_TRUE(train.Start(
      Command("rgmt", run, {"--actors", "2", "--iterations", "4", "--run-dir", dir.path()})));
  ASSERT_EQ(train.Wait(240), 0);
  auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
  const std::vector<store::IterationRow> its = db->ListIterations().value();
  ASSERT_EQ(its.size(), 4u);
  EXPECT_EQ(its.back().iteration, 4);
  for (const store::IterationRow& it : its)
    EXPECT_EQ(it.samples, 2 * 4 * 8) << "two actors' chunks per batch";
  const std::vector<store::BinRow> bins = db->ListBins("acquisition").value();
  ASSERT_GE(bins.size(), 5u);
  double p = 0;
  for (const store::BinRow& b : bins) p += b.probability;
  EXPECT_NEAR(p, 1.0, 1e-9);
  const std::vector<store::ActorRow> actors = db->ListActors().value();
  ASSERT_EQ(actors.size(), 2u);
  for (const store::ActorRow& a : actors) {
    EXPECT_EQ(a.envs, 4);
    EXPECT_EQ(a.role_summary, "acquisition:4 consolidation:0");
    EXPECT_NE(a.state, store::ActorState::kLost);
    EXPECT_NE(::kill(static_cast<pid_t>(a.pid), 0), 0)
        << "actor " << a.actor_id << " outlived the launcher";
  }
  for (const char* log : {"coordinator", "learner", "actor_0", "actor_1"}) {
    EXPECT_TRUE(std::filesystem::exists(dir.File(std::string("logs/") + log + ".log"))) << log;
  }
  EXPECT_EQ(ActorParams(dir.File("checkpoints/latest.rgmtw")).size() > 0, true);
}

// Sync mode, one actor, fixed seeds: the DDS processes give the in-process trainer's weights,
// bit for bit, even with a stranger publishing on the run's topics meanwhile (its messages,
// of another run id, are refused and counted).
//
// The learner and the actor start first and wait (the actor for the coordinator's sampling
// table, the learner for the actor's chunks); the stranger publishes once it has matched
// them; only then does the coordinator start the run. So its messages are queued before the
// run's own, however slow discovery is on a loaded machine.
TEST_F(RuntimeTest, OneSyncActorMatchesTheInProcessTrainerAndIgnoresAnotherRunId) {
  const std::string run = bus::testing::UniqueRunId("determinism");
  testing::TempDir dds_dir, local_dir;
  constexpr int kUpdates = 6;
  std::vector<std::string> sets = Sets(run);
  sets.push_back("runtime.num_actors=1");
  config::RunConfig cfg = config::LoadRunConfig(kConfig, sets).value();
  auto bus = bus::MakeBus(cfg.runtime(), run).value();
  auto weights = protocol::MakePublisher(*bus, protocol::kWeights).value();
  auto chunks = protocol::MakePublisher(*bus, protocol::kTrajectories).value();
  auto heartbeats = protocol::MakeSubscriber(*bus, protocol::kHeartbeats, 64).value();
  const std::vector<std::string> one_actor = {"--set", "runtime.num_actors=1"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), one_actor.begin(), one_actor.end());
    return args;
  };
  ChildProcess coordinator, learner, actor;
  ASSERT_TRUE(learner.Start(Command(
      "rgmt-learner", run,
      with({"--run-dir", dds_dir.path(), "--iterations", std::to_string(kUpdates), "--quiet"}))));
  ASSERT_TRUE(actor.Start(Command("rgmt-actor", run, with({"--actor-id", "0"}))));
  const double deadline = Now() + 120;
  while ((weights->NumMatched() < 1 || chunks->NumMatched() < 1) && Now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_GE(weights->NumMatched(), 1) << "no actor came up";
  ASSERT_GE(chunks->NumMatched(), 1) << "no learner came up";
  wire::Heartbeat h;
  bool heard_actor = false;
  while (!heard_actor && Now() < deadline) heard_actor = heartbeats->Take(bus::Duration(0.5), &h);
  ASSERT_TRUE(heard_actor) << "no heartbeat from the actor";
  protocol::HeaderStamper stranger("another-run", "stranger");
  wire::PolicyWeights w;
  stranger.Stamp(protocol::kWeights, w.mutable_header());
  w.set_version(1000);
  w.set_num_params(0);
  ASSERT_TRUE(weights->Publish(w, bus::Duration(1)).ok());
  for (int i = 0; i < 3; ++i) {
    wire::TrajectoryChunk c;
    stranger.Stamp(protocol::kTrajectories, c.mutable_header());
    c.set_num_envs(1);
    ASSERT_TRUE(chunks->Publish(c, bus::Duration(1)).ok());
  }
  ASSERT_TRUE(weights->raw().Flush(bus::Duration(10)).ok());
  ASSERT_TRUE(chunks->raw().Flush(bus::Duration(10)).ok());
  ASSERT_TRUE(
      coordinator.Start(Command("rgmt-coordinator", run, with({"--run-dir", dds_dir.path()}))));
  int64_t actor_refused = 0;
  // Until the actor's last heartbeat (it sends one as it stops).
  while (heartbeats->Take(bus::Duration(10.0), &h)) {
    actor_refused = std::max<int64_t>(actor_refused, h.refused());
    if (h.state() == wire::Heartbeat::STOPPING) break;
  }
  ASSERT_EQ(learner.Wait(240), 0);
  ASSERT_EQ(actor.Wait(60), 0);
  ASSERT_EQ(coordinator.Wait(60), 0);
  EXPECT_GE(actor_refused, 1) << "the actor's heartbeats did not count the stranger's weights";
  // The learner's count of refused chunks, in the last row of metrics.csv.
  StatusOr<metrics_log::MetricsColumn> refused =
      metrics_log::ReadMetricsColumn(dds_dir.path(), "runtime/refused_chunks");
  ASSERT_TRUE(refused.ok()) << refused.status().message();
  ASSERT_FALSE(refused->values.empty());
  EXPECT_GE(refused->values.back(), 1.0) << "the stranger's chunks were not refused";

  cfg.mutable_runtime()->set_num_actors(1);
  ASSERT_TRUE(TrainAlone(cfg, local_dir, kUpdates));
  ExpectSameLatestActor(dds_dir, local_dir, "DDS processes and the in-process trainer");
  if (HasFatalFailure()) return;
  const Eigen::VectorXf a = ActorParams(dds_dir.File("checkpoints/latest.rgmtw"));
  const Eigen::VectorXf before = ActorParams(dds_dir.File("checkpoints/ckpt_000004.rgmtw"));
  EXPECT_GT((a - before).cwiseAbs().maxCoeff(), 0.0f) << "the last updates changed nothing";
}

// `rgmt train --learner-ranks 2`: the learner runs as 2 MPI ranks (mpirun, shared memory)
// that split every mini-batch's gradient slots; the weights after K updates are the
// in-process trainer's, bit for bit.
TEST_F(RuntimeTest, TwoLearnerRanksGiveTheInProcessTrainersWeights) {
  ASSERT_TRUE(learner::LearnerRanks::Available()) << "built without MPI (libopenmpi-dev)";
  const std::string run = bus::testing::UniqueRunId("ranks");
  testing::TempDir mpi_dir, local_dir;
  constexpr int kUpdates = 4;
  std::vector<std::string> sets = Sets(run);
  // 8 samples per mini-batch in chunks of 2: 4 slots, 2 on each rank.
  sets.push_back("runtime.learner_chunk_size=2");
  sets.push_back("runtime.num_actors=1");
  std::vector<std::string> args = {"--actors",        "1",
                                   "--iterations",    std::to_string(kUpdates),
                                   "--run-dir",       mpi_dir.path(),
                                   "--learner-ranks", "2",
                                   "--set",           "runtime.learner_chunk_size=2"};
  ChildProcess train;
  ASSERT_TRUE(train.Start(Command("rgmt", run, args)));
  ASSERT_EQ(train.Wait(240), 0);
  StatusOr<std::string> log = ReadFile(mpi_dir.File("logs/learner.log"));
  ASSERT_TRUE(log.ok());
  EXPECT_NE(log->find("learner rank 1 of 2: following rank 0"), std::string::npos) << *log;
  EXPECT_NE(log->find("learner rank 1: stopped at update " + std::to_string(kUpdates)),
            std::string::npos)
      << *log;

  ASSERT_TRUE(TrainAlone(config::LoadRunConfig(kConfig, sets).value(), local_dir, kUpdates));
  ExpectSameLatestActor(mpi_dir, local_dir, "2 learner ranks and one process");
}

// Two `rgmt train` of one config (the same run id) at once on one machine: each launcher
// draws its run's nonce, so the runs never meet; both finish, each with the weights the
// in-process trainer gives alone, bit for bit.
TEST_F(RuntimeTest, TwoRunsOfOneConfigAtOnceNeverMeetAndEachGivesItsResultAlone) {
  const std::string run = bus::testing::UniqueRunId("twins");
  testing::TempDir a_dir, b_dir, local_dir;
  constexpr int kUpdates = 4;
  std::vector<std::string> sets = Sets(run);
  sets.push_back("runtime.num_actors=1");
  auto args = [&](const testing::TempDir& dir) {
    return std::vector<std::string>{
        "--actors",  "1",        "--iterations", std::to_string(kUpdates),
        "--run-dir", dir.path(), "--quiet"};
  };
  ChildProcess a, b;
  ASSERT_TRUE(a.Start(Command("rgmt", run, args(a_dir))));
  ASSERT_TRUE(b.Start(Command("rgmt", run, args(b_dir))));
  ASSERT_EQ(a.Wait(300), 0);
  ASSERT_EQ(b.Wait(120), 0);
  const config::RunConfig a_cfg = config::LoadRunConfig(a_dir.File("config.textproto"), {}).value();
  const config::RunConfig b_cfg = config::LoadRunConfig(b_dir.File("config.textproto"), {}).value();
  EXPECT_EQ(a_cfg.run_id(), run);
  EXPECT_EQ(b_cfg.run_id(), run);
  EXPECT_FALSE(a_cfg.runtime().run_nonce().empty());
  EXPECT_NE(a_cfg.runtime().run_nonce(), b_cfg.runtime().run_nonce());

  ASSERT_TRUE(TrainAlone(config::LoadRunConfig(kConfig, sets).value(), local_dir, kUpdates));
  ExpectSameLatestActor(a_dir, local_dir, "the first of two runs at once and the run alone");
  ExpectSameLatestActor(b_dir, local_dir, "the second of two runs at once and the run alone");
}

// A secured run (`rgmt security init`, runtime.security.dir) trains while strangers on its bus,
// an open participant and participants with another CA's learner and actor certificates,
// publish STOP on its control topic, weights and trajectory chunks all along, with the run's
// bus id in every header. Nothing of theirs is read: the run reaches its updates (a STOP
// taken would end it) with the in-process trainer's weights, bit for bit, and its processes
// log the strangers as refused.
TEST_F(RuntimeTest, ASecuredRunTrainsAndRefusesStrangersOnItsTopics) {
  const std::string run = bus::testing::UniqueRunId("secured");
  testing::TempDir sec, dir, local_dir;
  ASSERT_TRUE(bus::InitSecurityDir(sec.File("run"), {}).ok());
  ASSERT_TRUE(bus::InitSecurityDir(sec.File("other"), {}).ok());
  constexpr int kUpdates = 4;
  std::vector<std::string> sets = Sets(run);
  sets.push_back("runtime.num_actors=1");
  sets.push_back("runtime.run_nonce=strangers");  // the strangers know the run's topics
  const config::RunConfig open_cfg = config::LoadRunConfig(kConfig, sets).value();
  config::RunConfig foreign_cfg = open_cfg;
  foreign_cfg.mutable_runtime()->mutable_security()->set_dir(sec.File("other"));
  const std::string bus_run = bus::BusRunId(open_cfg.runtime(), run);
  std::vector<std::unique_ptr<bus::Bus>> buses;
  buses.push_back(bus::MakeBus(open_cfg.runtime(), run).value());
  buses.push_back(bus::MakeBus(foreign_cfg.runtime(), run, "learner").value());
  buses.push_back(bus::MakeBus(foreign_cfg.runtime(), run, "actor").value());
  using bus::QosKind;
  using bus::TypedPublisher;
  auto open_stop = protocol::MakePublisher(*buses[0], protocol::kControl).value();
  auto open_weights = protocol::MakePublisher(*buses[0], protocol::kWeights).value();
  auto open_chunks = protocol::MakePublisher(*buses[0], protocol::kTrajectories).value();
  auto foreign_stop = protocol::MakePublisher(*buses[1], protocol::kControl).value();
  auto foreign_weights = protocol::MakePublisher(*buses[1], protocol::kWeights).value();
  auto foreign_chunks = protocol::MakePublisher(*buses[2], protocol::kTrajectories).value();
  std::atomic<bool> done{false};
  std::thread strangers([&] {
    protocol::HeaderStamper stamper(bus_run, "learner-stranger");
    while (!done.load()) {
      wire::RunControl stop;
      stamper.Stamp(protocol::kControl, stop.mutable_header());
      stop.set_command(wire::RunControl::STOP);
      stop.set_learner_version(1000);
      stop.set_target_version(1000);
      wire::PolicyWeights w;
      stamper.Stamp(protocol::kWeights, w.mutable_header());
      w.set_version(1000);
      w.set_num_params(4);
      w.set_params(std::string(16, '\0'));
      wire::TrajectoryChunk c;
      stamper.Stamp(protocol::kTrajectories, c.mutable_header());
      c.set_actor_id(0);
      c.set_policy_version(1);
      for (auto* p : {&open_stop, &foreign_stop}) (void)(*p)->Publish(stop, bus::Duration(0));
      for (auto* p : {&open_weights, &foreign_weights}) (void)(*p)->Publish(w, bus::Duration(0));
      for (auto* p : {&open_chunks, &foreign_chunks}) (void)(*p)->Publish(c, bus::Duration(0));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  ChildProcess train;
  ASSERT_TRUE(train.Start(
      Command("rgmt", run,
              {"--actors", "1", "--iterations", std::to_string(kUpdates), "--run-dir", dir.path(),
               "--quiet", "--set", "runtime.num_actors=1", "--set", "runtime.run_nonce=strangers",
               "--set", "runtime.security.dir=" + sec.File("run"), "--set",
               // 1 in 20 runs, our actor's handshake with our learner never
               // completed while the strangers handshook (Fast DDS 2.9.1):
               // the actor gives up and is restarted (runtime.timing.peer_wait_s)
               "runtime.timing.peer_wait_s=15"})));
  const int rc = train.Wait(240);
  done.store(true);
  strangers.join();
  ASSERT_EQ(rc, 0) << RunLogs(dir);
  auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
  EXPECT_EQ(LastIteration(*db), kUpdates);
  // Both kinds of stranger are named (which process sees which first is a matter of timing:
  // the run is over in about a second).
  const std::string logs = RunLogs(dir);
  EXPECT_NE(logs.find("refused participant"), std::string::npos) << logs;
  EXPECT_NE(logs.find("it has no certificate"), std::string::npos) << logs;
  EXPECT_NE(logs.find("its certificate is of another CA"), std::string::npos) << logs;
  ASSERT_TRUE(TrainAlone(config::LoadRunConfig(kConfig, sets).value(), local_dir, kUpdates));
  ExpectSameLatestActor(dir, local_dir, "a secured run among strangers and the run alone");
}

// An actor or a learner that never reaches its peers (nobody else on the bus) says so and
// exits 1 after runtime.timing.peer_wait_s instead of waiting forever; under `rgmt train` it would
// be restarted with a participant of its own.
TEST_F(RuntimeTest, AnActorOrLearnerWithoutPeersExitsAfterPeerWait) {
  const std::string run = bus::testing::UniqueRunId("alone");
  testing::TempDir dir;
  for (const std::string binary : {"rgmt-actor", "rgmt-learner"}) {
    ChildProcess p;
    const std::string err = dir.File(binary + ".err");
    std::vector<std::string> args = {"--set", "runtime.timing.peer_wait_s=1.5"};
    if (binary == "rgmt-actor") {
      args.insert(args.end(), {"--actor-id", "0"});
    } else {
      args.insert(args.end(), {"--run-dir", dir.path()});
    }
    ASSERT_TRUE(p.Start(Command(binary, run, args), err));
    EXPECT_EQ(p.Wait(60), 1) << binary;
    const StatusOr<std::string> text = ReadFile(err);
    ASSERT_TRUE(text.ok());
    EXPECT_NE(
        text->find("(runtime.timing.peer_wait_s): discovery or authentication never completed"),
        std::string::npos)
        << binary << ": " << *text;
  }
}

// Synchronous PPO with an "actor" that sends heartbeats (so it is live) but never a chunk:
// each batch waits runtime.timing.sync_straggler_timeout_s for it, then goes on without it, named
// in the learner's log; the run reaches its updates.
TEST_F(RuntimeTest, AnActorWithHeartbeatsButNoChunksDoesNotHoldTheSyncBatch) {
  const std::string run = bus::testing::UniqueRunId("straggler");
  testing::TempDir dir;
  constexpr int kUpdates = 3;
  SilentActor silent_actor(run);
  const std::vector<std::string> extra = {"--set", "runtime.num_actors=1", "--set",
                                          "runtime.timing.sync_straggler_timeout_s=1.5"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ChildProcess coordinator, learner, actor;
  const std::string learner_log = dir.File("learner_stderr.log");
  EXPECT_TRUE(coordinator.Start(Command("rgmt-coordinator", run, with({"--run-dir", dir.path()}))));
  EXPECT_TRUE(learner.Start(
      Command("rgmt-learner", run,
              with({"--run-dir", dir.path(), "--iterations", std::to_string(kUpdates), "--quiet"})),
      learner_log));
  EXPECT_TRUE(actor.Start(Command("rgmt-actor", run, with({"--actor-id", "0"}))));
  const int learner_rc = learner.Wait(240);
  silent_actor.Stop();
  ASSERT_EQ(learner_rc, 0) << "the learner did not finish (held by the silent actor?)";
  EXPECT_EQ(actor.Wait(60), 0);
  EXPECT_EQ(coordinator.Wait(60), 0);
  StatusOr<std::string> log = ReadFile(learner_log);
  ASSERT_TRUE(log.ok());
  EXPECT_NE(log->find("goes on without actor(s) 7"), std::string::npos) << *log;
  EXPECT_NE(log->find("learner: stopped at update " + std::to_string(kUpdates)), std::string::npos)
      << *log;
}

// A run that makes no update (its only actor frozen with SIGSTOP) is reported by the launcher
// after runtime.supervision.stall_warning_s; thawed, it goes on (a frozen peer outlives its DDS
// lease, and what it sends right after it thaws can be lost: the actor sends its chunk again after
// runtime.timing.sync_resend_s without new weights), and Ctrl-C ends it cleanly.
TEST_F(RuntimeTest, ARunWithoutUpdatesIsReportedAndGoesOnWhenItsActorThaws) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("stall");
  const std::string launcher_log = dir.File("launcher_stderr.log");
  std::vector<std::string> args = {"--actors",
                                   "1",
                                   "--iterations",
                                   "100000",
                                   "--run-dir",
                                   dir.path(),
                                   "--quiet",
                                   "--set",
                                   "runtime.supervision.stall_warning_s=2",
                                   "--set",
                                   "runtime.timing.sync_resend_s=2"};
  ChildProcess train;
  ASSERT_TRUE(train.Start(Command("rgmt", run, args), launcher_log));
  std::optional<store::ActorRow> actor = WaitForUpdatesAndActor0(dir);
  ASSERT_TRUE(actor.has_value()) << "no progress";
  ASSERT_EQ(::kill(static_cast<pid_t>(actor->pid), SIGSTOP), 0);
  const double deadline = Now() + 60;
  bool warned = false;
  while (!warned && Now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    StatusOr<std::string> log = ReadFile(launcher_log);
    warned = log.ok() && log->find("no new update for 2 s") != std::string::npos;
  }
  ::kill(static_cast<pid_t>(actor->pid), SIGCONT);
  EXPECT_TRUE(warned) << "the launcher did not report the stalled run";
  int64_t at_thaw = 0;
  ASSERT_TRUE(WaitForDb(dir.File("run.db"), 1,
                        [&](store::RunDb& db) { return (at_thaw = LastIteration(db)) > 0; }));
  EXPECT_TRUE(WaitForDb(dir.File("run.db"), 120,
                        [&](store::RunDb& db) { return LastIteration(db) > at_thaw; }))
      << "the thawed run made no update; learner: "
      << ReadFile(dir.File("logs/learner.log")).value()
      << "\nactor: " << ReadFile(dir.File("logs/actor_0.log")).value()
      << "\ncoordinator: " << ReadFile(dir.File("logs/coordinator.log")).value();
  ::kill(train.pid(), SIGINT);
  const int exit_code = train.Wait(120);
  const StatusOr<std::string> launcher = ReadFile(launcher_log);
  EXPECT_EQ(exit_code, 0) << "launcher: "
                          << (launcher.ok() ? *launcher : launcher.status().message())
                          << RunLogs(dir);
  // Whether the thawed actor's first chunk was lost this time (and sent again).
  StatusOr<std::string> actor_log = ReadFile(dir.File("logs/actor_0.log"));
  if (actor_log.ok() && actor_log->find("new writers") != std::string::npos) {
    std::cerr << "stall: the actor sent its chunk again after the thaw\n";
  }
  StatusOr<std::string> learner_log = ReadFile(dir.File("logs/learner.log"));
  if (learner_log.ok() && learner_log->find("sent again for actor") != std::string::npos) {
    std::cerr << "stall: the learner sent its weights again for the thawed actor's old chunk\n";
  }
}

// An actor frozen for longer than its DDS lease whose chunk then gets no answer (here: the
// learner frozen too, for less than its lease) exits to rejoin as a new participant after two
// resends, and the launcher restarts it: Fast DDS 2.9.1 does not always match a participant
// again that a peer dropped (fastdds_workarounds.h). Thawed, the run goes on.
TEST_F(RuntimeTest, AnActorUnheardAfterAFreezeLongerThanItsLeaseRejoinsAsANewProcess) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("rejoin");
  std::vector<std::string> args = {"--actors",
                                   "1",
                                   "--iterations",
                                   "100000",
                                   "--run-dir",
                                   dir.path(),
                                   "--quiet",
                                   "--set",
                                   "runtime.bus.lease_duration_s=6",
                                   "--set",
                                   "runtime.timing.sync_resend_s=1",
                                   "--set",
                                   "runtime.timing.peer_lost_s=60"};
  ChildProcess train;
  ASSERT_TRUE(train.Start(Command("rgmt", run, args), dir.File("launcher_stderr.log")));
  std::optional<store::ActorRow> actor = WaitForUpdatesAndActor0(dir);
  ASSERT_TRUE(actor.has_value()) << "no progress";
  pid_t learner = -1;
  for (const auto& [pid, name] : ChildrenOf(train.pid())) {
    if (name == "rgmt-learner") learner = pid;
  }
  ASSERT_GT(learner, 0);
  const pid_t frozen = static_cast<pid_t>(actor->pid);
  ASSERT_EQ(::kill(frozen, SIGSTOP), 0);
  std::this_thread::sleep_for(std::chrono::seconds(8));  // > the lease
  ASSERT_EQ(::kill(learner, SIGSTOP), 0);
  ASSERT_EQ(::kill(frozen, SIGCONT), 0);
  const std::string actor_log = dir.File("logs/actor_0.log");
  bool exited = false;
  for (const double deadline = Now() + 30; !exited && Now() < deadline;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    exited = ::kill(frozen, 0) != 0;
  }
  ::kill(learner, SIGCONT);
  const StatusOr<std::string> log = ReadFile(actor_log);
  ASSERT_TRUE(log.ok());
  EXPECT_TRUE(exited) << "the unheard actor did not exit; its log:\n" << *log;
  EXPECT_NE(log->find("exiting to rejoin the run as a new one"), std::string::npos) << *log;
  int64_t at_thaw = 0;
  ASSERT_TRUE(WaitForDb(dir.File("run.db"), 1,
                        [&](store::RunDb& db) { return (at_thaw = LastIteration(db)) > 0; }));
  EXPECT_TRUE(WaitForDb(dir.File("run.db"), 120,
                        [&](store::RunDb& db) {
                          actor = ActorRow(db, 0);
                          return LastIteration(db) > at_thaw + 1 && actor.has_value() &&
                                 actor->pid != frozen;
                        }))
      << "no progress after the rejoin; " << RunLogs(dir);
  ::kill(train.pid(), SIGINT);
  EXPECT_EQ(train.Wait(120), 0) << RunLogs(dir);
}

// Chaos at small scale: while `rgmt train` runs N updates, SIGKILL hits an actor, the
// learner, the coordinator, an actor, the learner and the coordinator again, each once the run
// has made progress since the last. The launcher restarts each (the learner with --resume):
// the run reaches N updates and exits 0; every update 1..N is in run.db, which passes
// PRAGMA integrity_check; every checkpoint loads and the last is update N; no process of the
// run is left, nor a shared-memory pool of one. (tests/bench/chaos_bench.sh runs it longer,
// at random.)
TEST_F(RuntimeTest, ChaosKillsOfEveryProcessAreSurvivedAndTheRunReachesItsUpdates) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("chaos");
  constexpr int kUpdates = 40;
  const std::string db_path = dir.File("run.db");
  std::vector<std::string> args = {"--actors",
                                   "2",
                                   "--iterations",
                                   std::to_string(kUpdates),
                                   "--run-dir",
                                   dir.path(),
                                   "--quiet",
                                   "--set",
                                   "runtime.supervision.max_restarts=10",
                                   "--set",
                                   "runtime.supervision.restart_backoff_s=0.2"};
  ChildProcess train;
  const std::string launcher_log = dir.File("launcher_stderr.log");
  ASSERT_TRUE(train.Start(Command("rgmt", run, args), launcher_log));
  auto launcher_says = [&] {
    StatusOr<std::string> text = ReadFile(launcher_log);
    return text.ok() ? *text : std::string();
  };
  const std::vector<std::string> victims = {"rgmt-actor", "rgmt-learner", "rgmt-coordinator",
                                            "rgmt-actor", "rgmt-learner", "rgmt-coordinator"};
  std::vector<pid_t> seen;
  std::vector<int64_t> learner_killed_at;  // the last update in run.db at each learner kill
  int64_t last = 0;
  for (size_t k = 0; k < victims.size(); ++k) {
    const int64_t after = last + 3;
    ASSERT_TRUE(WaitForDb(db_path, 180,
                          [&](store::RunDb& db) { return (last = LastIteration(db)) >= after; }))
        << "no progress after kill " << k << "; " << launcher_says();
    pid_t victim = -1;
    for (const auto& [pid, name] : ChildrenOf(train.pid())) {
      seen.push_back(pid);
      if (name == victims[k] && victim < 0) victim = pid;
    }
    ASSERT_GT(victim, 0) << "no " << victims[k] << " to kill";
    ASSERT_EQ(::kill(victim, SIGKILL), 0);
    const double killed_at = Now();
    std::cerr << "chaos: killed " << victims[k] << " (pid " << victim << ") at update " << last
              << "\n";
    const int64_t at_kill = last;
    if (victims[k] == "rgmt-learner") learner_killed_at.push_back(at_kill);
    ASSERT_TRUE(
        WaitForDb(db_path, 180, [&](store::RunDb& db) { return LastIteration(db) > at_kill; }))
        << "the run did not recover from killing " << victims[k];
    std::cerr << "chaos: update " << at_kill + 1 << " came " << Now() - killed_at
              << " s after the kill\n";
  }
  ASSERT_EQ(train.Wait(300), 0) << launcher_says();
  StatusOr<std::string> log = ReadFile(launcher_log);
  ASSERT_TRUE(log.ok());
  EXPECT_NE(log->find("learner died (killed by"), std::string::npos) << *log;
  EXPECT_NE(log->find("starting it again"), std::string::npos) << *log;
  // Each restarted learner resumed from its last checkpoint (every 2 updates), not from
  // scratch: "learner: resumed from ... at update N" with N within a checkpoint of the kill.
  const StatusOr<std::string> learner_text = ReadFile(dir.File("logs/learner.log"));
  ASSERT_TRUE(learner_text.ok()) << learner_text.status().message();
  const std::string& learner_log = *learner_text;
  std::vector<int64_t> resumed_at;
  for (size_t at = learner_log.find("learner: resumed from "); at != std::string::npos;
       at = learner_log.find("learner: resumed from ", at + 1)) {
    const size_t n = learner_log.find(" at update ", at);
    ASSERT_NE(n, std::string::npos) << learner_log.substr(at, 200);
    resumed_at.push_back(std::stoll(learner_log.substr(n + 11)));
  }
  ASSERT_EQ(resumed_at.size(), learner_killed_at.size()) << learner_log;
  for (size_t i = 0; i < resumed_at.size(); ++i) {
    EXPECT_GE(resumed_at[i], std::max<int64_t>(1, learner_killed_at[i] - 2))
        << "restart " << i << " resumed at " << resumed_at[i] << ", killed at update "
        << learner_killed_at[i];
    EXPECT_LE(resumed_at[i], learner_killed_at[i] + 4);  // updates between the read and the kill
  }

  auto db = store::RunDb::Open(db_path, store::Mode::kReadOnly).value();
  const std::vector<store::IterationRow> its = db->ListIterations().value();
  ASSERT_EQ(its.size(), static_cast<size_t>(kUpdates)) << "updates missing from run.db";
  for (int i = 0; i < kUpdates; ++i) EXPECT_EQ(its[i].iteration, i + 1);
  const StatusOr<store::Table> check = db->Query("PRAGMA integrity_check");
  ASSERT_TRUE(check.ok()) << check.status().message();
  ASSERT_EQ(check->rows.size(), 1u);
  EXPECT_EQ(check->rows[0][0], "ok");
  int checkpoints = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.File("checkpoints"))) {
    StatusOr<nn::WeightsFile> f = nn::ReadWeightsFile(e.path().string());
    EXPECT_TRUE(f.ok()) << e.path() << ": " << f.status().message();
    ++checkpoints;
  }
  EXPECT_GE(checkpoints, kUpdates / 2);
  const nn::WeightsFile latest = nn::ReadWeightsFile(dir.File("checkpoints/latest.rgmtw")).value();
  EXPECT_EQ(latest.GetInt("learner.version").value_or(-1), kUpdates);
  for (pid_t pid : seen) EXPECT_NE(::kill(pid, 0), 0) << "pid " << pid << " of the run outlived it";
  bus::ShmCleanupOptions leftover;
  leftover.only_pids = seen;
  leftover.min_age_s = 0;
  leftover.dry_run = true;
  leftover.name_prefix = "fast_datasharing_";
  StatusOr<bus::ShmCleanupReport> r = bus::RemoveLeftoverShmFiles(leftover);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->removed.empty()) << r->removed.size()
                                  << " shared-memory pools of the run left, e.g. " << r->removed[0];
}

// A full disk at a checkpoint (here a file size limit, RLIMIT_FSIZE, below the ~2.3 MB
// checkpoint of this config; the bus's shared-memory segments, logs and run.db stay under it): the checkpoint is not
// written, latest.rgmtw stays the previous one byte for byte, no temp file is left, run.db
// holds every update and passes PRAGMA integrity_check; the learner names what was kept and
// ends the run, the launcher does not retry it and exits 3.
TEST_F(RuntimeTest, AFullDiskAtACheckpointKeepsTheLastOneAndTheDatabaseAndEndsTheRun) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("fulldisk");
  ChildProcess first;
  ASSERT_TRUE(first.Start(Command("rgmt", run,
                                  {"--actors", "1", "--iterations", "2", "--run-dir", dir.path(),
                                   "--quiet", "--set", "runtime.bus.shm_segment_mb=1"})));
  ASSERT_EQ(first.Wait(240), 0);
  const std::string latest = dir.File("checkpoints/latest.rgmtw");
  const std::string before = ReadFile(latest).value();
  ASSERT_GT(before.size(), size_t{1} << 20) << "the checkpoint must be larger than the limit below";

  // 1.5 MiB: above the 1 MiB shared-memory segments of the bus, below the checkpoint.
  std::vector<std::string> argv = {"/bin/bash", "-c", "ulimit -f 1536 && exec \"$@\"", "bash"};
  for (const std::string& a :
       Command("rgmt", run,
               {"--actors", "1", "--iterations", "2", "--resume", "--run-dir", dir.path(),
                "--quiet", "--set", "runtime.bus.shm_segment_mb=1"})) {
    argv.push_back(a);
  }
  const std::string err_path = dir.File("launcher_stderr.log");
  ChildProcess second;
  ASSERT_TRUE(second.Start(argv, err_path));
  EXPECT_EQ(second.Wait(240), 3) << ReadFile(err_path).value();
  const std::string err = ReadFile(err_path).value();
  EXPECT_NE(err.find("the checkpoint of update 4 was not written (latest.rgmtw is still update 2)"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("File too large"), std::string::npos) << err;
  EXPECT_EQ(err.find("starting it again"), std::string::npos) << "a full disk was retried: " << err;
  EXPECT_EQ(ReadFile(latest).value(), before) << "latest.rgmtw changed";
  EXPECT_FALSE(std::filesystem::exists(dir.File("checkpoints/ckpt_000004.rgmtw")));
  for (const auto& e : std::filesystem::directory_iterator(dir.File("checkpoints"))) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos)
        << "left behind: " << e.path();
  }
  auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
  EXPECT_EQ(LastIteration(*db), 4);
  const StatusOr<store::Table> check = db->Query("PRAGMA integrity_check");
  ASSERT_TRUE(check.ok()) << check.status().message();
  EXPECT_EQ(check->rows.at(0).at(0), "ok");
}

// A STOP the run's learner did not send (another run given the same run id and the same
// runtime.run_nonce, on purpose here) stops the coordinator and the actors; the learner is
// left with nobody to feed it. The launcher must not wait forever: it stops the learner
// (which checkpoints), names the cause and exits 1.
TEST_F(RuntimeTest, AStopFromElsewhereEndsTheRunWithAnErrorInsteadOfAHang) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("orphan");
  std::vector<std::string> args = {"--actors",
                                   "1",
                                   "--iterations",
                                   "100000",
                                   "--run-dir",
                                   dir.path(),
                                   "--quiet",
                                   "--set",
                                   "runtime.supervision.orphaned_learner_timeout_s=3",
                                   "--set",
                                   "runtime.run_nonce=joined"};
  ChildProcess train;
  ASSERT_TRUE(train.Start(Command("rgmt", run, args)));
  ASSERT_TRUE(WaitForDb(dir.File("run.db"), 120, [](store::RunDb& db) {
    return LastIteration(db) >= 2;
  })) << "no progress";
  std::vector<std::string> sets = Sets(run);
  sets.push_back("runtime.run_nonce=joined");
  config::RunConfig cfg = config::LoadRunConfig(kConfig, sets).value();
  auto bus = bus::MakeBus(cfg.runtime(), run).value();
  auto control = protocol::MakePublisher(*bus, protocol::kControl).value();
  protocol::HeaderStamper other_learner(bus->run_id(),
                                        "learner");  // the same identity: accepted by all
  wire::RunControl stop;
  other_learner.Stamp(protocol::kControl, stop.mutable_header());
  stop.set_command(wire::RunControl::STOP);
  ASSERT_TRUE(control->Publish(stop, bus::Duration(1)).ok());
  (void)control->raw().Flush(bus::Duration(10));
  const double t0 = Now();
  EXPECT_EQ(train.Wait(120), 1) << "the launcher did not end the orphaned run with exit 1"
                                << RunLogs(dir);
  EXPECT_LT(Now() - t0, 90);
  StatusOr<std::string> log = ReadFile(dir.File("logs/learner.log"));
  ASSERT_TRUE(log.ok());
  EXPECT_NE(log->find("learner: stopped at update"), std::string::npos) << *log;
  EXPECT_TRUE(std::filesystem::exists(dir.File("checkpoints/latest.rgmtw")))
      << "the stopped learner left no checkpoint";
}

// Coordinator, learner and 2 actors as separate processes: a SIGKILLed actor is marked lost
// and the run goes on; restarted, it rejoins with the current weights; a SIGKILLed learner,
// restarted with --resume, continues from its last checkpoint; SIGTERM ends the run cleanly.
TEST_F(RuntimeTest, KilledActorIsLostRestartedActorRejoinsAndTheLearnerResumes) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("faults");
  const std::string db_path = dir.File("run.db");
  const std::vector<std::string> run_dir = {"--run-dir", dir.path()};
  ChildProcess coordinator, learner, actor0, actor1;
  ASSERT_TRUE(coordinator.Start(Command("rgmt-coordinator", run, run_dir)));
  ASSERT_TRUE(learner.Start(Command(
      "rgmt-learner", run, {"--run-dir", dir.path(), "--iterations", "100000", "--quiet"})));
  ASSERT_TRUE(actor0.Start(Command("rgmt-actor", run, {"--actor-id", "0"})));
  ASSERT_TRUE(actor1.Start(Command("rgmt-actor", run, {"--actor-id", "1"})));
  ASSERT_TRUE(WaitForDb(db_path, 120, [](store::RunDb& db) { return LastIteration(db) >= 3; }))
      << "no progress";

  actor1.Kill();
  ASSERT_TRUE(WaitForDb(db_path, 30, [](store::RunDb& db) {
    auto a = ActorRow(db, 1);
    return a && a->state == store::ActorState::kLost;
  })) << "the killed actor was not marked lost";
  int64_t after_loss = 0;
  ASSERT_TRUE(WaitForDb(db_path, 5,
                        [&](store::RunDb& db) { return (after_loss = LastIteration(db)) > 0; }));
  ASSERT_TRUE(WaitForDb(db_path, 60, [&](store::RunDb& db) {
    auto last = db.LastIteration();
    return last.ok() && last->has_value() && (**last).iteration >= after_loss + 3 &&
           (**last).samples == 4 * 8;
  })) << "the run did not go on with one actor";

  ChildProcess actor1_again;
  ASSERT_TRUE(actor1_again.Start(Command("rgmt-actor", run, {"--actor-id", "1"})));
  int64_t at_rejoin = 0;
  ASSERT_TRUE(
      WaitForDb(db_path, 5, [&](store::RunDb& db) { return (at_rejoin = LastIteration(db)) > 0; }));
  std::string seen;  // the last state polled, for the failure message
  ASSERT_TRUE(WaitForDb(
      db_path, 60,
      [&](store::RunDb& db) {
        auto a = ActorRow(db, 1);
        auto last = db.LastIteration();
        const bool have_last = last.ok() && last->has_value();
        seen = "actor 1 " + std::string(a ? store::ActorStateName(a->state) : "absent") +
               ", policy version " + std::to_string(a ? a->policy_version : -1) +
               " (rejoined at update " + std::to_string(at_rejoin) + "); last update " +
               std::to_string(have_last ? (**last).iteration : -1) + " with " +
               std::to_string(have_last ? (**last).samples : -1) + " samples";
        return a && a->state == store::ActorState::kAlive && a->policy_version >= at_rejoin &&
               have_last && (**last).samples == 2 * 4 * 8;
      }))
      << "the restarted actor did not rejoin with the current weights: " << seen;

  // The learner dies; its last checkpoint is even (checkpoint_every=2).
  learner.Kill();
  const double killed_at = protocol::UnixTime();
  StatusOr<nn::WeightsFile> ckpt = nn::ReadWeightsFile(dir.File("checkpoints/latest.rgmtw"));
  ASSERT_TRUE(ckpt.ok()) << ckpt.status().message();
  const int64_t resumed_from = ckpt->GetInt("learner.version").value_or(-1);
  ASSERT_GE(resumed_from, 2);
  ChildProcess learner_again;
  ASSERT_TRUE(learner_again.Start(Command(
      "rgmt-learner", run, {"--run-dir", dir.path(), "--iterations", "3", "--resume", "--quiet"})));
  // --iterations 3 from the checkpoint: the learner ends the run at resumed_from + 3.
  ASSERT_EQ(learner_again.Wait(120), 0);
  EXPECT_EQ(coordinator.Wait(30), 0);
  EXPECT_EQ(actor0.Wait(30), 0);
  EXPECT_EQ(actor1_again.Wait(30), 0);
  auto db = store::RunDb::Open(db_path, store::Mode::kReadOnly).value();
  const std::vector<store::IterationRow> its = db->ListIterations().value();
  ASSERT_FALSE(its.empty());
  EXPECT_EQ(its.back().iteration, resumed_from + 3);
  for (const store::IterationRow& it : its) {
    if (it.iteration <= resumed_from) {
      EXPECT_LT(it.wall_time, killed_at)
          << "iteration " << it.iteration << " was redone: not resumed";
    } else {
      EXPECT_GT(it.wall_time, killed_at) << "iteration " << it.iteration;
    }
  }
}

// An actor whose learner dies (SIGKILL, nothing restarts it) sees the weights topic lose its
// last writer and exits 5 after runtime.timing.peer_lost_s, naming the learner, instead of
// resending its chunk forever (the sync wait) and holding its node's job until the time limit.
TEST_F(RuntimeTest, AnActorWhoseLearnerIsGoneExitsAfterPeerLost) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("peerlost");
  const std::vector<std::string> extra = {"--set", "runtime.num_actors=1", "--set",
                                          "runtime.timing.peer_lost_s=3"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ChildProcess coordinator, learner, actor;
  const std::string actor_log = dir.File("actor_stderr.log");
  ASSERT_TRUE(coordinator.Start(Command("rgmt-coordinator", run, with({"--run-dir", dir.path()}))));
  ASSERT_TRUE(learner.Start(Command(
      "rgmt-learner", run, with({"--run-dir", dir.path(), "--iterations", "100000", "--quiet"}))));
  ASSERT_TRUE(actor.Start(Command("rgmt-actor", run, with({"--actor-id", "0"})), actor_log));
  ASSERT_TRUE(WaitForDb(dir.File("run.db"), 120, [](store::RunDb& db) {
    return LastIteration(db) >= 2;
  })) << "no progress";
  learner.Kill();
  const double killed_at = Now();
  // Lost after the DDS lease (runtime.bus.lease_duration_s, 2 s) and then peer_lost_s (3 s).
  EXPECT_EQ(actor.Wait(60), 5);
  const double took = Now() - killed_at;
  EXPECT_GE(took, 3.0);
  EXPECT_LT(took, 30.0);
  const StatusOr<std::string> text = ReadFile(actor_log);
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("the learner is gone: no writer of its weights on the bus for"),
            std::string::npos)
      << *text;
  EXPECT_NE(text->find("(runtime.timing.peer_lost_s)"), std::string::npos) << *text;
  coordinator.Kill();
}

// A learner whose only "actor" heartbeats but never sends a chunk (the straggler timeout
// never starts: it counts from a first chunk) ends the run after runtime.timing.no_progress_s:
// it publishes STOP (the coordinator ends cleanly), writes its checkpoint and exits 4,
// naming what the actor last reported.
TEST_F(RuntimeTest, ALearnerWithoutChunksEndsTheRunAfterNoProgress) {
  const std::string run = bus::testing::UniqueRunId("noprogress");
  testing::TempDir dir;
  SilentActor silent_actor(run);
  const std::vector<std::string> extra = {"--set", "runtime.num_actors=1",
                                          "--set", "runtime.timing.no_progress_s=3",
                                          "--set", "runtime.timing.sync_straggler_timeout_s=1"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ChildProcess coordinator, learner;
  const std::string learner_log = dir.File("learner_stderr.log");
  ASSERT_TRUE(coordinator.Start(Command("rgmt-coordinator", run, with({"--run-dir", dir.path()}))));
  ASSERT_TRUE(learner.Start(
      Command("rgmt-learner", run, with({"--run-dir", dir.path(), "--iterations", "5", "--quiet"})),
      learner_log));
  const double started = Now();
  const int learner_rc = learner.Wait(120);
  const double took = Now() - started;
  silent_actor.Stop();
  EXPECT_EQ(learner_rc, 4);
  EXPECT_GE(took, 3.0);
  EXPECT_EQ(coordinator.Wait(60), 0) << "the coordinator did not follow the learner's STOP";
  const StatusOr<std::string> text = ReadFile(learner_log);
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("no chunk from any actor for 3 s while waiting for version 0 "
                       "(runtime.timing.no_progress_s)"),
            std::string::npos)
      << *text;
  EXPECT_NE(text->find("actor 7 COLLECTING at version 0, 0 chunks sent"), std::string::npos)
      << *text;
  EXPECT_NE(text->find("(silent-host pid 0)"), std::string::npos) << *text;
  // Its heartbeats carry no step progress: the learner said the rollout is stuck.
  EXPECT_NE(text->find("learner: actor 7 heartbeats but took no env step for"), std::string::npos)
      << *text;
  EXPECT_NE(text->find("0 env steps (the last"), std::string::npos) << *text;
  EXPECT_TRUE(std::filesystem::exists(dir.File("checkpoints/latest.rgmtw")));
}

// `rgmt train` does not restart a learner that ran out of its progress bound (exit 4): the
// run ends at once with exit 4 instead of waiting the bound again max_restarts times.
TEST_F(RuntimeTest, TheLauncherEndsARunWhoseLearnerMadeNoProgress) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("noprogress_train");
  ChildProcess train;
  const std::string launcher_log = dir.File("launcher_stderr.log");
  // A bound shorter than the actors' start-up: the first batch never comes in time.
  ASSERT_TRUE(train.Start(Command("rgmt", run,
                                  {"--actors", "1", "--iterations", "5", "--run-dir", dir.path(),
                                   "--quiet", "--set", "runtime.timing.no_progress_s=0.001"}),
                          launcher_log));
  EXPECT_EQ(train.Wait(120), 4);
  const StatusOr<std::string> text = ReadFile(launcher_log);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->find("starting it again"), std::string::npos) << *text;
  EXPECT_NE(text->find("(runtime.timing.no_progress_s)"), std::string::npos)
      << *text << RunLogs(dir);
}

// A coordinator whose learner's control topic loses its last writer exits 5 after
// runtime.timing.peer_lost_s, naming the learner, instead of publishing tables forever.
TEST_F(RuntimeTest, ACoordinatorWhoseLearnerIsGoneExitsAfterPeerLost) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("coordlost");
  const std::vector<std::string> extra = {"--set", "runtime.num_actors=1", "--set",
                                          "runtime.timing.peer_lost_s=3"};
  auto with = [&](std::vector<std::string> args) {
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ChildProcess coordinator, learner, actor;
  const std::string coordinator_log = dir.File("coordinator_stderr.log");
  ASSERT_TRUE(coordinator.Start(Command("rgmt-coordinator", run, with({"--run-dir", dir.path()})),
                                coordinator_log));
  ASSERT_TRUE(learner.Start(Command(
      "rgmt-learner", run, with({"--run-dir", dir.path(), "--iterations", "100000", "--quiet"}))));
  ASSERT_TRUE(actor.Start(Command("rgmt-actor", run, with({"--actor-id", "0"}))));
  ASSERT_TRUE(WaitForDb(dir.File("run.db"), 120, [](store::RunDb& db) {
    return LastIteration(db) >= 2;
  })) << "no progress";
  learner.Kill();
  const double killed_at = Now();
  EXPECT_EQ(coordinator.Wait(60), 5);
  const double took = Now() - killed_at;
  EXPECT_GE(took, 3.0);
  EXPECT_LT(took, 30.0);
  const StatusOr<std::string> text = ReadFile(coordinator_log);
  ASSERT_TRUE(text.ok());
  EXPECT_NE(
      text->find("coordinator: the learner is gone: no writer of its control topic on the bus for"),
      std::string::npos)
      << *text;
  actor.Kill();
}

// Bad start-up input exits 2 with a message and leaves nothing running.
TEST_F(RuntimeTest, StageTwoWithoutABaseIsRefusedAtStartUp) {
  testing::TempDir dir;
  const std::string run = bus::testing::UniqueRunId("refuse");
  ChildProcess train;
  ASSERT_TRUE(train.Start(
      Command("rgmt", run, {"--stage", "2", "--actors", "1", "--run-dir", dir.path()})));
  EXPECT_EQ(train.Wait(120), 2);
  // Both the learner (no --from) and the coordinator (no stratification) refuse; whichever
  // the launcher sees first stops the other, so one of the two logs holds its reason.
  const std::string learner =
      ReadFile(dir.File("logs/learner.log")).ok() ? *ReadFile(dir.File("logs/learner.log")) : "";
  const std::string coord = ReadFile(dir.File("logs/coordinator.log")).ok()
                                ? *ReadFile(dir.File("logs/coordinator.log"))
                                : "";
  EXPECT_TRUE(learner.find("give --from CKPT") != std::string::npos ||
              coord.find("rgmt stratify") != std::string::npos)
      << learner << "\n"
      << coord;
}

}  // namespace
}  // namespace rgmt::deploy
