#include "common/metrics_log/metrics_logger.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "common/metrics_log/event_reader.h"
#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::metrics_log {
namespace {

TEST(MetricsLoggerTest, CommitWritesOneRowAndOneEventPerTag) {
  testing::TempDir dir;
  auto logger = MetricsLogger::Create({.run_dir = dir.File("run")});
  ASSERT_TRUE(logger.ok()) << logger.status().ToString();
  MetricsLogger& m = **logger;
  m.Log("loss/policy", 0.5);
  m.Log("reward", 2.0);
  m.Log("loss/policy", 0.25);  // replaces, keeps its column position
  EXPECT_EQ(m.NumPending(), 2u);
  ASSERT_TRUE(m.Commit(10).ok());
  EXPECT_EQ(m.NumPending(), 0u);
  ASSERT_TRUE(m.Commit(11).ok());  // nothing logged: nothing written
  m.Log("reward", 3.0);
  ASSERT_TRUE(m.Commit(12).ok());

  const auto events = ReadEventFile(m.event_file_path());  // flushed by Commit
  ASSERT_TRUE(events.ok()) << events.status().ToString();
  ASSERT_EQ(events->scalars.size(), 3u);
  EXPECT_EQ(events->scalars[0].tag, "loss/policy");
  EXPECT_EQ(events->scalars[0].step, 10);
  EXPECT_EQ(events->scalars[0].value, 0.25f);
  EXPECT_EQ(events->scalars[1].tag, "reward");
  EXPECT_EQ(events->scalars[1].value, 2.0f);
  EXPECT_EQ(events->scalars[2].step, 12);
  EXPECT_EQ(events->scalars[0].wall_time, events->scalars[1].wall_time);

  const std::string csv = *ReadFile(m.csv_path());
  char wall[32];
  std::snprintf(wall, sizeof(wall), "%.6f", events->scalars[0].wall_time);
  EXPECT_EQ(csv.substr(0, csv.find('\n') + 1), "step,wall_time,loss/policy,reward\n");
  EXPECT_NE(csv.find(std::string("\n10,") + wall + ",0.25,2\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",,3\n"), std::string::npos) << csv;
  EXPECT_EQ(csv.find("\n11,"), std::string::npos) << csv;

  ASSERT_TRUE(m.Close().ok());
  ASSERT_TRUE(m.Close().ok());
  m.Log("late", 1.0);
  EXPECT_EQ(m.Commit(13).code(), StatusCode::kFailedPrecondition);
}

TEST(MetricsLoggerTest, WritersAreOptional) {
  testing::TempDir dir;
  auto tb = MetricsLogger::Create({.run_dir = dir.File("tb"), .csv = false});
  ASSERT_TRUE(tb.ok());
  EXPECT_EQ((*tb)->csv_path(), "");
  auto csv = MetricsLogger::Create({.run_dir = dir.File("csv"), .tensorboard = false});
  ASSERT_TRUE(csv.ok());
  EXPECT_EQ((*csv)->event_file_path(), "");
  for (MetricsLogger* m : {tb->get(), csv->get()}) {
    m->Log("x", 1.0);
    ASSERT_TRUE(m->Commit(0).ok());
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("tb/metrics.csv")));
  EXPECT_EQ(ListEventFiles(dir.File("csv"))->size(), 0u);
  EXPECT_EQ(ReadEventFile((*tb)->event_file_path())->scalars.size(), 1u);

  auto none = MetricsLogger::Create({.run_dir = "", .tensorboard = false, .csv = false});
  ASSERT_TRUE(none.ok());
  (*none)->Log("x", 1.0);
  EXPECT_TRUE((*none)->Commit(0).ok());
  const auto bad = MetricsLogger::Create({});
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("run_dir"), std::string::npos);
}

TEST(MetricsLoggerTest, CsvErrorIsReturnedButEventsAreStillWritten) {
  testing::TempDir dir;
  auto logger = MetricsLogger::Create({.run_dir = dir.path()});
  ASSERT_TRUE(logger.ok());
  (*logger)->Log("a", 1.0);
  ASSERT_TRUE((*logger)->Commit(0).ok());
  (*logger)->Log("a", 2.0);
  (*logger)->Log("b", 3.0);
  const Status status = (*logger)->Commit(1);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("tag \"b\" is not a column"), std::string::npos);
  EXPECT_EQ((*logger)->NumPending(), 0u);
  EXPECT_EQ(ReadEventFile((*logger)->event_file_path())->scalars.size(), 3u);
}

TEST(MetricsLoggerTest, ResumedRunKeepsCsvAndStartsANewEventFile) {
  testing::TempDir dir;
  for (int run = 0; run < 2; ++run) {
    auto logger = MetricsLogger::Create({.run_dir = dir.path()});
    ASSERT_TRUE(logger.ok()) << logger.status().ToString();
    (*logger)->Log("a", run);
    ASSERT_TRUE((*logger)->Commit(run).ok());
    ASSERT_TRUE((*logger)->Close().ok());
  }
  const std::string csv = *ReadFile(dir.File("metrics.csv"));
  EXPECT_EQ(csv.find("step,wall_time,a\n"), 0u);
  EXPECT_EQ(csv.find("step", 1), std::string::npos) << csv;
  EXPECT_EQ(ListEventFiles(dir.path())->size(), 2u);
}

TEST(MetricsLoggerTest, LogFromManyThreads) {
  testing::TempDir dir;
  auto logger = MetricsLogger::Create({.run_dir = dir.path(), .csv = false});
  ASSERT_TRUE(logger.ok());
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      const std::string prefix = std::string("t").append(std::to_string(t)).append("/");
      for (int i = 0; i < 100; ++i) (*logger)->Log(prefix + std::to_string(i), i);
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ((*logger)->NumPending(), 400u);
  ASSERT_TRUE((*logger)->Commit(0).ok());
  EXPECT_EQ(ReadEventFile((*logger)->event_file_path())->scalars.size(), 400u);
}

}  // namespace
}  // namespace rgmt::metrics_log
