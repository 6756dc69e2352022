// One writer and readers in other threads and processes, as when `rgmt stats` reads the
// database of a live run: no reader or writer fails, and every read is one consistent
// snapshot (a batch of bins is seen whole or not at all).
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include "common/store/run_db.h"
#include "tests/testing/testing.h"

namespace rgmt::store {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kMotions = 20;
constexpr int kClips = 3 * kMotions;
constexpr int kBinsPerClip = 20;
constexpr int kBins = kClips * kBinsPerClip;
constexpr int kRounds = 50;
constexpr char kRole[] = "acquisition";

// Every bin with visits = round: a reader that sees mixed visits saw a torn batch.
std::vector<BinRow> Round(int round) {
  std::vector<BinRow> bins;
  for (int i = 0; i < kBins; ++i) {
    bins.push_back({i / kBinsPerClip, i % kBinsPerClip, i, kRole, 1e-3 * round, round, round / 2,
                    1.0 / kBins, 1700000000.0 + round});
  }
  return bins;
}

IterationRow Iteration(int round) {
  IterationRow it;
  it.iteration = round;
  it.wall_time = 1700000000.0 + round;
  it.samples = 1000;
  it.kl = 0.01;
  return it;
}

Status WriteRound(RunDb& db, int round) {
  return db.InTransaction([&]() -> Status {
    RGMT_RETURN_IF_ERROR(db.UpsertBins(Round(round)));
    return db.UpsertIteration(Iteration(round));
  });
}

// Creates the schema, the motions and clips and round 0; closes the file.
void Seed(const std::string& path) {
  auto db = RunDb::Open(path, Mode::kReadWrite);
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  std::vector<MotionRow> motions;
  std::vector<ClipRow> clips;
  for (int m = 0; m < kMotions; ++m) {
    std::string name = "motion_";
    name += std::to_string(m);
    motions.push_back({m, name, "test", 50, 1500});
    for (int c = 0; c < 3; ++c)
      clips.push_back(
          {3 * m + c, m, c, 500 * c, 500, ClipSet::kUnassigned, std::nullopt, std::nullopt, kRole});
  }
  ASSERT_TRUE((*db)->UpsertMotions(motions).ok());
  ASSERT_TRUE((*db)->UpsertClips(clips).ok());
  ASSERT_TRUE(WriteRound(**db, 0).ok());
}

// Reads until it has seen round `last` or `timeout` passes. Returns "" when every read
// succeeded and was consistent, else the first problem; counts reads in `reads`.
std::string ReadUntil(const std::string& path, int last, std::chrono::seconds timeout, int* reads) {
  auto opened = RunDb::Open(path, Mode::kReadOnly);
  if (!opened.ok()) return opened.status().ToString();
  RunDb& db = **opened;
  const auto deadline = Clock::now() + timeout;
  int64_t seen = -1;
  while (true) {
    auto bins = db.ListBins(kRole);
    if (!bins.ok()) return bins.status().ToString();
    if (bins->size() != kBins) return "saw " + std::to_string(bins->size()) + " bins";
    const int64_t round = bins->front().visits;
    for (const BinRow& bin : *bins) {
      if (bin.visits != round) {
        return "torn batch: visits " + std::to_string(bin.visits) + " beside " +
               std::to_string(round);
      }
    }
    if (round < seen) return "went back from round " + std::to_string(seen);
    seen = round;
    auto iteration = db.LastIteration();
    if (!iteration.ok()) return iteration.status().ToString();
    if (!iteration->has_value()) return "no iteration";
    auto actors = db.ListActors();
    if (!actors.ok()) return actors.status().ToString();
    ++*reads;
    if (round == last && (*iteration)->iteration == last) return "";
    if (Clock::now() > deadline) return "timed out at round " + std::to_string(round);
  }
}

class RunDbConcurrencyTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_NO_FATAL_FAILURE(Seed(path_)); }
  rgmt::testing::TempDir dir_;
  std::string path_ = dir_.File("run.db");
};

TEST_F(RunDbConcurrencyTest, ReaderThreadWhileWriterWrites) {
  int reads = 0;
  auto reader = std::async(std::launch::async, [&] {
    return ReadUntil(path_, kRounds, std::chrono::seconds(60), &reads);
  });
  auto writer = RunDb::Open(path_, Mode::kReadWrite);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  for (int round = 1; round <= kRounds; ++round) {
    const Status status = WriteRound(**writer, round);
    ASSERT_TRUE(status.ok()) << status.ToString();
  }
  EXPECT_EQ(reader.get(), "");
  EXPECT_GT(reads, 1);
}

TEST_F(RunDbConcurrencyTest, ReaderProcessWhileWriterWrites) {
  // Fork before this process opens the file again: SQLite connections must not cross a fork.
  const pid_t child = fork();
  ASSERT_NE(child, -1);
  if (child == 0) {
    int reads = 0;
    const std::string problem = ReadUntil(path_, kRounds, std::chrono::seconds(60), &reads);
    if (!problem.empty()) std::fprintf(stderr, "reader process: %s\n", problem.c_str());
    _exit(problem.empty() && reads > 0 ? 0 : 1);
  }
  {
    auto writer = RunDb::Open(path_, Mode::kReadWrite);
    ASSERT_TRUE(writer.ok()) << writer.status().ToString();
    for (int round = 1; round <= kRounds; ++round) {
      const Status status = WriteRound(**writer, round);
      ASSERT_TRUE(status.ok()) << status.ToString();
    }
  }
  int wstatus = 0;
  ASSERT_EQ(waitpid(child, &wstatus, 0), child);
  ASSERT_TRUE(WIFEXITED(wstatus));
  EXPECT_EQ(WEXITSTATUS(wstatus), 0);
}

TEST_F(RunDbConcurrencyTest, ReaderIsNotBlockedByAnOpenWriteTransaction) {
  auto writer = RunDb::Open(path_, Mode::kReadWrite);
  ASSERT_TRUE(writer.ok());
  auto reader = RunDb::Open(path_, Mode::kReadOnly);
  ASSERT_TRUE(reader.ok());
  const Status status = (*writer)->InTransaction([&]() -> Status {
    RGMT_RETURN_IF_ERROR((*writer)->UpsertBins(Round(1)));
    const auto start = Clock::now();
    auto during = std::async(std::launch::async, [&] { return (*reader)->ListBins(kRole); });
    auto bins = during.get();
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 1.0);
    EXPECT_TRUE(bins.ok()) << bins.status().ToString();
    if (bins.ok()) {
      EXPECT_EQ(bins->front().visits, 0);  // the committed snapshot
    }
    return OkStatus();
  });
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ((*reader)->ListBins(kRole)->front().visits, 1);
}

TEST_F(RunDbConcurrencyTest, SecondWriterWaitsForTheLockInsteadOfFailing) {
  auto first = RunDb::Open(path_, Mode::kReadWrite);
  ASSERT_TRUE(first.ok());
  std::promise<void> locked;
  std::future<Status> second;
  const Status status = (*first)->InTransaction([&]() -> Status {
    RGMT_RETURN_IF_ERROR((*first)->UpsertBins(Round(1)));
    second = std::async(std::launch::async, [&] {
      auto db = RunDb::Open(path_, Mode::kReadWrite);
      if (!db.ok()) return db.status();
      locked.set_value();
      return WriteRound(**db, 2);
    });
    if (locked.get_future().wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
      return DeadlineExceededError("second writer did not open");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    return OkStatus();
  });
  ASSERT_TRUE(status.ok()) << status.ToString();
  const Status later = second.get();
  EXPECT_TRUE(later.ok()) << later.ToString();
  auto check = RunDb::Open(path_, Mode::kReadOnly);
  ASSERT_TRUE(check.ok());
  EXPECT_EQ((*check)->ListBins(kRole)->front().visits, 2);
}

}  // namespace
}  // namespace rgmt::store
