#include "coordinator/coordinator.h"

#include <gtest/gtest.h>

#include <thread>

#include "common/bus/in_memory_bus.h"
#include "common/config/config.h"
#include "common/protocol/protocol.h"
#include "common/sim/sampler.h"
#include "common/store/run_db.h"
#include "tests/testing/testing.h"

namespace rgmt::coordinator {
namespace {

using bus::Duration;
using bus::QosKind;

config::RunConfig SmallConfig(const std::vector<std::string>& extra = {}) {
  std::vector<std::string> sets = {"runtime.timing.actor_timeout_s=1.5",
                                   "runtime.timing.sampling_publish_period_s=0.1",
                                   "sampling.ema_alpha=0.5"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return config::LoadRunConfig(std::string(RGMT_SOURCE_DIR) + "/deploy/configs/small.textproto",
                               sets)
      .value();
}

// Fake actors and a fake learner on the coordinator's bus.
struct Harness {
  explicit Harness(const config::RunConfig& cfg) {
    bus::InMemoryBusOptions o;
    o.run_id = cfg.run_id();
    o.domain = bus::InMemoryBus::NewDomain();
    bus = bus::InMemoryBus::Create(o).value();
    reports = protocol::MakePublisher(*bus, protocol::kEpisodes).value();
    heartbeats = protocol::MakePublisher(*bus, protocol::kHeartbeats).value();
    control = protocol::MakePublisher(*bus, protocol::kControl).value();
    tables = protocol::MakeSubscriber(*bus, protocol::kSampling, 64).value();
  }
  void Heartbeat(int actor) {
    wire::Heartbeat h;
    stamper.Stamp(protocol::kHeartbeats, h.mutable_header());
    h.set_actor_id(actor);
    h.set_num_envs(4);
    h.set_num_acquisition(4);
    ASSERT_TRUE(heartbeats->Publish(h, Duration(1)).ok());
  }
  void Report(int actor, int64_t version, std::vector<std::pair<int, bool>> episodes) {
    wire::EpisodeReport r;
    stamper.Stamp(protocol::kEpisodes, r.mutable_header());
    r.set_actor_id(actor);
    r.set_policy_version(version);
    for (auto [bin, failed] : episodes) {
      wire::EpisodeSummary* e = r.add_episodes();
      e->set_role(0);
      e->set_start_bin(bin);
      e->set_end_bin(bin);
      e->set_failed(failed);
    }
    ASSERT_TRUE(reports->Publish(r, Duration(1)).ok());
  }
  // Publishes a RunControl `command` stamped by `from`.
  void Control(protocol::HeaderStamper& from, wire::RunControl::Command command,
               int64_t learner_version = 0) {
    wire::RunControl c;
    from.Stamp(protocol::kControl, c.mutable_header());
    c.set_command(command);
    c.set_learner_version(learner_version);
    ASSERT_TRUE(control->Publish(c, Duration(1)).ok());
  }
  // The newest table within `seconds`.
  wire::SamplingTable Latest(double seconds) {
    wire::SamplingTable t, last;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      if (tables->Take(Duration(0.02), &t)) last = t;
    }
    return last;
  }
  // Waits up to `seconds` for a table with through_version >= v.
  std::optional<wire::SamplingTable> WaitThrough(int64_t v, double seconds) {
    wire::SamplingTable t;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      if (tables->Take(Duration(0.02), &t) && t.through_version() >= v) return t;
    }
    return std::nullopt;
  }

  std::unique_ptr<bus::InMemoryBus> bus;
  protocol::HeaderStamper stamper{"small", "fake"};
  std::unique_ptr<bus::TypedPublisher<wire::EpisodeReport>> reports;
  std::unique_ptr<bus::TypedPublisher<wire::Heartbeat>> heartbeats;
  std::unique_ptr<bus::TypedPublisher<wire::RunControl>> control;
  std::unique_ptr<bus::TypedSubscriber<wire::SamplingTable>> tables;
};

TEST(CoordinatorTest, SyncFoldsAVersionOnceEveryLiveActorReportedThenMarksTheSilentOneLost) {
  const config::RunConfig cfg = SmallConfig();
  testing::TempDir dir;
  Harness h(cfg);
  std::atomic<bool> stop{false};
  auto c = CoordinatorService::Create({cfg, dir.path(), &stop}, h.bus.get()).value();
  Status result;
  std::thread run([&] { result = c->Run(); });

  wire::SamplingTable first = h.Latest(0.3);
  ASSERT_EQ(first.through_version(), -1);
  ASSERT_EQ(first.acquisition_clips_size(), 5);  // the shipped library, Stage I: every clip
  EXPECT_EQ(first.consolidation_clips_size(), 0);
  const int B = first.probabilities_size();
  ASSERT_GE(B, 5);

  h.Heartbeat(0);
  h.Heartbeat(1);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // both known before any report
  h.Report(0, 0, {{0, true}, {0, true}});
  EXPECT_EQ(h.Latest(0.4).through_version(), -1) << "actor 1 has not reported version 0";
  h.Report(1, 0, {{2, false}});
  std::optional<wire::SamplingTable> t0 = h.WaitThrough(0, 2.0);
  ASSERT_TRUE(t0.has_value());
  // The same episodes through the sampler, in actor order, give the same table.
  std::vector<int> frames;
  // Bins follow the table's clip order; rebuild the layout from the library the same way.
  {
    const auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
    for (int32_t clip : first.acquisition_clips())
      frames.push_back(static_cast<int>(db->ListClips().value()[clip].frames));
  }
  sim::BinSampler expected(sim::BinLayout(frames, 50.0, cfg.sampling().bin_duration_s()),
                           sim::SamplingOptions::FromConfig(cfg.sampling()));
  expected.RecordEpisode(0, 0, true);
  expected.RecordEpisode(0, 0, true);
  expected.RecordEpisode(2, 2, false);
  ASSERT_EQ(t0->probabilities_size(), B);
  for (int b = 0; b < B; ++b)
    EXPECT_DOUBLE_EQ(t0->probabilities(b), expected.probabilities()[b]) << "bin " << b;
  EXPECT_GT(t0->probabilities(0), t0->probabilities(1));
  EXPECT_EQ(t0->episodes(), 3);

  // Actor 1 falls silent while actor 0 keeps beating: version 1 completes once actor 1 is
  // lost (1.5 s).
  std::atomic<bool> beating{true};
  std::thread beat([&] {
    while (beating.load()) {
      h.Heartbeat(0);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  h.Report(0, 1, {});
  EXPECT_EQ(h.Latest(0.5).through_version(), 0);
  std::optional<wire::SamplingTable> t1 = h.WaitThrough(1, 4.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the next database write
  beating.store(false);
  beat.join();
  ASSERT_TRUE(t1.has_value()) << "a lost actor must not hold the run";

  h.Control(h.stamper, wire::RunControl::STOP);
  run.join();
  ASSERT_TRUE(result.ok()) << result.message();
  EXPECT_EQ(c->counters().lost, 1);

  const auto db = store::RunDb::Open(dir.File("run.db"), store::Mode::kReadOnly).value();
  const std::vector<store::BinRow> bins = db->ListBins("acquisition").value();
  ASSERT_EQ(static_cast<int>(bins.size()), B);
  EXPECT_EQ(bins[0].visits, 2);
  EXPECT_EQ(bins[0].failures, 2);
  EXPECT_EQ(bins[2].visits, 1);
  EXPECT_EQ(bins[2].failures, 0);
  EXPECT_DOUBLE_EQ(bins[0].ema, expected.ema()[0]);
  const std::vector<store::ActorRow> actors = db->ListActors().value();
  ASSERT_EQ(actors.size(), 2u);
  // Actor 1 was lost; at the end, actor 0 (alive until STOP) is recorded as stopped.
  EXPECT_EQ(actors[0].state, store::ActorState::kStopped);
  EXPECT_EQ(actors[1].state, store::ActorState::kLost);

  // A restarted coordinator continues from the stored EMAs.
  std::atomic<bool> stop2{true};
  Harness h2(cfg);
  auto c2 = CoordinatorService::Create({cfg, dir.path(), &stop2}, h2.bus.get()).value();
  ASSERT_TRUE(c2->Run().ok());
  const wire::SamplingTable again = h2.Latest(0.2);
  ASSERT_EQ(again.probabilities_size(), B);
  for (int b = 0; b < B; ++b) EXPECT_DOUBLE_EQ(again.probabilities(b), t1->probabilities(b));
}

// The control topic has several writers: a STOP (here an operator's) followed at once by a
// RUN (the learner's next update) still stops the coordinator, which reads every queued
// control message and not only the newest.
TEST(CoordinatorTest, AStopIsNotLostBehindARunThatFollowsIt) {
  const config::RunConfig cfg = SmallConfig();
  testing::TempDir dir;
  Harness h(cfg);
  std::atomic<bool> stop{false};
  auto c = CoordinatorService::Create({cfg, dir.path(), &stop}, h.bus.get()).value();
  protocol::HeaderStamper learner{"small", "learner"};
  h.Control(h.stamper, wire::RunControl::STOP);
  h.Control(learner, wire::RunControl::RUN, 7);
  std::atomic<bool> done{false}, guard_stopped{false};
  std::thread guard([&] {  // ends a coordinator that missed the STOP, so the test fails, not hangs
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!done.load() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!done.load()) {
      guard_stopped.store(true);
      stop.store(true);
    }
  });
  const Status result = c->Run();
  done.store(true);
  guard.join();
  ASSERT_TRUE(result.ok()) << result.message();
  EXPECT_FALSE(guard_stopped.load()) << "the coordinator missed the STOP queued before a RUN";
}

TEST(CoordinatorTest, BadReportsAreRefusedAndCounted) {
  const config::RunConfig cfg = SmallConfig();
  testing::TempDir dir;
  Harness h(cfg);
  std::atomic<bool> stop{false};
  auto c = CoordinatorService::Create({cfg, dir.path(), &stop}, h.bus.get()).value();
  std::thread run([&] { (void)c->Run(); });
  h.Report(0, 0, {{100000, true}});  // a bin outside the table: ignored, not a crash
  wire::EpisodeReport other;
  protocol::HeaderStamper intruder("another-run", "x");
  intruder.Stamp(protocol::kEpisodes, other.mutable_header());
  other.set_actor_id(5);
  ASSERT_TRUE(h.reports->Publish(other, Duration(1)).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop.store(true);
  run.join();
  EXPECT_EQ(c->counters().refused, 1);
  EXPECT_EQ(c->counters().episodes, 0);
}

TEST(CoordinatorTest, StageTwoNeedsAStratification) {
  const config::RunConfig cfg = SmallConfig({"stage=STAGE_2", "variant=FULL"});
  testing::TempDir dir;
  Harness h(cfg);
  auto c = CoordinatorService::Create({cfg, dir.path(), nullptr}, h.bus.get());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(c.status().message().find("rgmt stratify"), std::string::npos) << c.status().message();
}

}  // namespace
}  // namespace rgmt::coordinator
