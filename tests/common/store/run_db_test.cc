#include "common/store/run_db.h"

#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <string>
#include <vector>

#include "common/util/files.h"
#include "tests/testing/testing.h"

namespace rgmt::store {
namespace {

using ::rgmt::testing::TempDir;
using ::rgmt::testing::WriteText;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::unique_ptr<RunDb> OpenOrDie(const std::string& path, Mode mode) {
  auto db = RunDb::Open(path, mode);
  EXPECT_TRUE(db.ok()) << db.status().ToString();
  return db.ok() ? std::move(db).value() : nullptr;
}

std::string QueryOne(RunDb& db, const std::string& sql) {
  auto table = db.Query(sql);
  EXPECT_TRUE(table.ok()) << table.status().ToString();
  if (!table.ok() || table->rows.empty()) return "";
  return table->rows[0][0];
}

MotionRow Motion(int64_t id) {
  return {id, "motion_" + std::to_string(id), "lafan/walk" + std::to_string(id) + ".csv", 50.0,
          1000 + id};
}

ClipRow Clip(int64_t id, int64_t motion_id) {
  ClipRow clip;
  clip.id = id;
  clip.motion_id = motion_id;
  clip.clip_index = static_cast<int>(id % 3);
  clip.start_frame = 500 * (id % 3);
  clip.frames = 500;
  return clip;
}

BinRow Bin(int64_t clip_id, int bin_index, const std::string& role, int64_t global_bin) {
  return {clip_id, bin_index, global_bin, role, 0.25, 10, 3, 1e-3, 1700000000.5};
}

// Motions 0..n_motions-1 with 3 clips each (clip id = 3 * motion + index).
void SeedClips(RunDb& db, int n_motions) {
  std::vector<MotionRow> motions;
  std::vector<ClipRow> clips;
  for (int m = 0; m < n_motions; ++m) {
    motions.push_back(Motion(m));
    for (int c = 0; c < 3; ++c) clips.push_back(Clip(3 * m + c, m));
  }
  ASSERT_TRUE(db.UpsertMotions(motions).ok());
  ASSERT_TRUE(db.UpsertClips(clips).ok());
}

class RunDbTest : public ::testing::Test {
 protected:
  std::string Path() const { return dir_.File("run.db"); }
  TempDir dir_;
};

TEST_F(RunDbTest, CreatesVersionedSchemaInWalMode) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  ASSERT_NE(db, nullptr);
  EXPECT_EQ(*db->SchemaVersion(), kSchemaVersion);
  EXPECT_EQ(kSchemaVersion, 1);
  EXPECT_EQ(QueryOne(*db, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(QueryOne(*db, "PRAGMA synchronous"), "1");  // NORMAL
  EXPECT_EQ(QueryOne(*db, "PRAGMA busy_timeout"), std::to_string(kBusyTimeoutMs));
  EXPECT_EQ(QueryOne(*db, "PRAGMA foreign_keys"), "1");
  EXPECT_EQ(QueryOne(*db, "PRAGMA application_id"), std::to_string(kApplicationId));
  auto tables = db->Query("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name");
  ASSERT_TRUE(tables.ok());
  std::vector<std::string> names;
  for (const auto& row : tables->rows) names.push_back(row[0]);
  EXPECT_EQ(names,
            (std::vector<std::string>{"actors", "bins", "clips", "iterations", "motions", "runs"}));
}

TEST_F(RunDbTest, ReopeningKeepsDataAndVersion) {
  {
    auto db = OpenOrDie(Path(), Mode::kReadWrite);
    ASSERT_TRUE(db->UpsertMotions({Motion(1)}).ok());
  }
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  EXPECT_EQ(*db->SchemaVersion(), kSchemaVersion);
  EXPECT_EQ(*db->ListMotions(), std::vector<MotionRow>{Motion(1)});
  auto ro = OpenOrDie(Path(), Mode::kReadOnly);
  EXPECT_EQ(*ro->SchemaVersion(), kSchemaVersion);
  EXPECT_EQ(*ro->ListMotions(), std::vector<MotionRow>{Motion(1)});
}

TEST_F(RunDbTest, RunsRoundTripAndUpsert) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  RunRow run{"r1", 1700000000.25, "seed: 3\nstage: STAGE_1\n", 1, "STAGE1"};
  RunRow other{"r0", 1600000000.0, "", 2, "PACE_STAR"};
  ASSERT_TRUE(db->UpsertRun(run).ok());
  ASSERT_TRUE(db->UpsertRun(other).ok());
  EXPECT_EQ(*db->ListRuns(), (std::vector<RunRow>{other, run}));
  run.stage = 2;
  run.config = "it's \"quoted\"; DROP TABLE runs; --";
  ASSERT_TRUE(db->UpsertRun(run).ok());
  EXPECT_EQ(*db->ListRuns(), (std::vector<RunRow>{other, run}));
}

TEST_F(RunDbTest, MotionsRoundTripAndRejectDuplicateNames) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  std::vector<MotionRow> motions = {Motion(2), Motion(0), Motion(1)};
  ASSERT_TRUE(db->UpsertMotions(motions).ok());
  motions[0].fps = 30;
  ASSERT_TRUE(db->UpsertMotions({motions[0]}).ok());
  EXPECT_EQ(*db->ListMotions(), (std::vector<MotionRow>{motions[1], motions[2], motions[0]}));
  MotionRow clash = Motion(9);
  clash.name = "motion_0";
  const Status status = db->UpsertMotions({clash});
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(status.message(), Path() + ": INSERT INTO motions: UNIQUE constraint"))
      << status.message();
}

TEST_F(RunDbTest, ClipsRoundTripWithNullsAndSets) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  SeedClips(*db, 2);
  ClipRow mastered = Clip(1, 0);
  mastered.set = ClipSet::kMastered;
  mastered.completion_rate = 1.0;
  mastered.evaluated_policy_version = 42;
  mastered.role = "consolidation";
  ClipRow challenging = Clip(4, 1);
  challenging.set = ClipSet::kChallenging;
  challenging.completion_rate = 0.4;
  challenging.evaluated_policy_version = 42;
  challenging.role = "acquisition";
  ASSERT_TRUE(db->UpsertClips({mastered, challenging}).ok());
  auto clips = db->ListClips();
  ASSERT_TRUE(clips.ok());
  ASSERT_EQ(clips->size(), 6u);
  EXPECT_EQ((*clips)[0], Clip(0, 0));
  EXPECT_FALSE((*clips)[0].completion_rate.has_value());
  EXPECT_FALSE((*clips)[0].evaluated_policy_version.has_value());
  EXPECT_EQ((*clips)[1], mastered);
  EXPECT_EQ((*clips)[4], challenging);
  EXPECT_EQ(*db->ListClips(ClipSet::kMastered), std::vector<ClipRow>{mastered});
  EXPECT_EQ(*db->ListClips(ClipSet::kChallenging), std::vector<ClipRow>{challenging});
  EXPECT_EQ(db->ListClips(ClipSet::kUnassigned)->size(), 4u);
}

TEST_F(RunDbTest, ClipOfUnknownMotionIsRefused) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  const Status status = db->UpsertClips({Clip(0, 77)});
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(status.message(), "INSERT INTO clips: FOREIGN KEY constraint failed"))
      << status.message();
}

TEST_F(RunDbTest, BinsRoundTripPerRole) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  SeedClips(*db, 1);
  std::vector<BinRow> bins = {Bin(2, 0, "acquisition", 1), Bin(0, 1, "acquisition", 0),
                              Bin(1, 0, "consolidation", 0)};
  bins[0].ema = 0.75;
  bins[0].visits = 1LL << 40;
  ASSERT_TRUE(db->UpsertBins(bins).ok());
  EXPECT_EQ(*db->ListBins("acquisition"), (std::vector<BinRow>{bins[1], bins[0]}));
  EXPECT_EQ(*db->ListBins("consolidation"), std::vector<BinRow>{bins[2]});
  EXPECT_TRUE(db->ListBins("nobody")->empty());
  bins[1].failures = 9;
  bins[1].probability = 0.5;
  ASSERT_TRUE(db->UpsertBins({bins[1]}).ok());
  EXPECT_EQ(*db->ListBins(), (std::vector<BinRow>{bins[1], bins[0], bins[2]}));
}

TEST_F(RunDbTest, ActorsRoundTrip) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  ActorRow a{"node1-100",        "node1", 100, "acquisition:26 consolidation:6", 32, 10.0, 12.5,
             ActorState::kAlive, 3};
  ActorRow b{"node0-7", "node0", 7, "acquisition:8", 8, 11.0, 11.0, ActorState::kLost, 1};
  ASSERT_TRUE(db->UpsertActor(a).ok());
  ASSERT_TRUE(db->UpsertActor(b).ok());
  EXPECT_EQ(*db->ListActors(), (std::vector<ActorRow>{b, a}));
  a.state = ActorState::kStopped;
  a.last_heartbeat = 99.0;
  a.policy_version = 4;
  ASSERT_TRUE(db->UpsertActors({a}).ok());
  EXPECT_EQ(*db->ListActors(), (std::vector<ActorRow>{b, a}));
}

IterationRow Iteration(int64_t i, bool stage2) {
  IterationRow it;
  it.iteration = i;
  it.wall_time = 1700000000.0 + i;
  it.samples = 24 * 4096;
  it.samples_per_s = 51234.5;
  it.policy_loss = -0.01 * i;
  it.value_loss = 0.5;
  it.entropy = 12.25;
  it.kl = 0.008;
  it.lr = 3e-4;
  it.clip_fraction = 0.1;
  it.explained_variance = 0.9;
  if (i % 2 == 0) {
    it.mean_episode_length = 250;
    it.mean_return = 31.5;
    it.success_rate = 0.75;
  }
  if (stage2) {
    it.rho = 0.3;
    it.rho_bar = 0.25;
    it.lambda_con = 0.5;
    it.l_con = 0.02;
    it.acquisition_samples = 80000;
    it.consolidation_samples = 18304;
    it.generalist_success = 0.6;
    it.specialist_success = 0.7;
    it.generalist_mpjpe = 40.5;
    it.specialist_mpjpe = 35.25;
  }
  return it;
}

TEST_F(RunDbTest, IterationsRoundTripWithNullableColumns) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  EXPECT_FALSE(db->LastIteration()->has_value());
  std::vector<IterationRow> all;
  for (int64_t i = 0; i < 10; ++i) {
    all.push_back(Iteration(i, i >= 5));
    ASSERT_TRUE(db->UpsertIteration(all.back()).ok());
  }
  EXPECT_EQ(*db->ListIterations(), all);
  EXPECT_EQ(*db->ListIterations(3, 2), (std::vector<IterationRow>{all[3], all[4]}));
  EXPECT_EQ(*db->ListIterations(8, 100), (std::vector<IterationRow>{all[8], all[9]}));
  EXPECT_TRUE(db->ListIterations(10)->empty());
  EXPECT_EQ(db->LastIteration()->value(), all[9]);
  EXPECT_FALSE(all[1].mean_return.has_value());
  EXPECT_EQ(QueryOne(*db, "SELECT count(*) FROM iterations WHERE rho IS NULL"), "5");
  all[9].kl = 0.02;
  ASSERT_TRUE(db->UpsertIteration(all[9]).ok());
  EXPECT_EQ(db->LastIteration()->value(), all[9]);
}

TEST_F(RunDbTest, UpsertsTenThousandBinsInOneTransaction) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  SeedClips(*db, 100);
  std::vector<BinRow> bins;
  for (int i = 0; i < 10000; ++i) bins.push_back(Bin(i % 300, i / 300, "acquisition", i));
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(db->UpsertBins(bins).ok());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 5.0);
  EXPECT_EQ(*db->ListBins("acquisition"), bins);
  // All or nothing: one bad row (unknown clip) at the end leaves every bin as it was.
  std::vector<BinRow> changed = bins;
  for (auto& bin : changed) bin.visits = 99;
  changed.push_back(Bin(100000, 0, "acquisition", 10000));
  const Status status = db->UpsertBins(changed);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(status.message(), "INSERT INTO bins: FOREIGN KEY")) << status.message();
  EXPECT_EQ(QueryOne(*db, "SELECT count(*) FROM bins WHERE visits = 99"), "0");
  EXPECT_EQ(QueryOne(*db, "SELECT count(*) FROM bins"), "10000");
}

TEST_F(RunDbTest, InTransactionCommitsOrRollsBackAndNests) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  const Status failed = db->InTransaction([&]() -> Status {
    RGMT_RETURN_IF_ERROR(db->UpsertMotions({Motion(0)}));
    return CancelledError("stop");
  });
  EXPECT_EQ(failed.code(), StatusCode::kCancelled);
  EXPECT_TRUE(db->ListMotions()->empty());
  const Status ok = db->InTransaction([&]() -> Status {
    RGMT_RETURN_IF_ERROR(db->UpsertMotions({Motion(0)}));
    // An inner batch that fails rolls back alone; the outer one goes on.
    EXPECT_FALSE(db->UpsertClips({Clip(0, 0), Clip(1, 55)}).ok());
    return db->UpsertClips({Clip(2, 0)});
  });
  EXPECT_TRUE(ok.ok()) << ok.ToString();
  EXPECT_EQ(*db->ListMotions(), std::vector<MotionRow>{Motion(0)});
  EXPECT_EQ(*db->ListClips(), std::vector<ClipRow>{Clip(2, 0)});
}

TEST_F(RunDbTest, ReadOnlyHandleRefusesWrites) {
  { OpenOrDie(Path(), Mode::kReadWrite); }
  auto db = OpenOrDie(Path(), Mode::kReadOnly);
  ASSERT_NE(db, nullptr);
  EXPECT_EQ(db->mode(), Mode::kReadOnly);
  const Status bins = db->UpsertBins({Bin(0, 0, "acquisition", 0)});
  EXPECT_EQ(bins.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(bins.message(), Path() + ": INSERT INTO bins: database opened read-only");
  for (const Status& status :
       {db->UpsertRun({}), db->UpsertMotions({Motion(0)}), db->UpsertClips({Clip(0, 0)}),
        db->UpsertActor({}), db->UpsertIteration({}),
        db->InTransaction([] { return OkStatus(); })}) {
    EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition);
    EXPECT_TRUE(Contains(status.message(), "database opened read-only")) << status.message();
  }
  // SQLite itself refuses too: the handle was opened with SQLITE_OPEN_READONLY.
  const auto raw = db->Query("DELETE FROM bins");
  ASSERT_FALSE(raw.ok());
  EXPECT_EQ(raw.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(raw.status().message(), "attempt to write a readonly database"))
      << raw.status().message();
  EXPECT_TRUE(db->ListBins()->empty());
}

TEST_F(RunDbTest, ReadOnlyNeedsAnExistingInitialisedFile) {
  const auto missing = RunDb::Open(Path(), Mode::kReadOnly);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(missing.status().message(), Path() + ": open read-only: no such file");
  WriteText(Path(), "");
  const auto empty = RunDb::Open(Path(), Mode::kReadOnly);
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(empty.status().message(), Path() + ": not initialised (schema version 0)"))
      << empty.status().message();
}

TEST_F(RunDbTest, PathsWithUriCharactersOpenReadOnly) {
  const std::string path = dir_.File("a b?c#d%20e&mode=rw.db");
  {
    auto db = OpenOrDie(path, Mode::kReadWrite);
    ASSERT_TRUE(db->UpsertMotions({Motion(3)}).ok());
  }
  auto ro = OpenOrDie(path, Mode::kReadOnly);
  ASSERT_NE(ro, nullptr);
  EXPECT_EQ(*ro->ListMotions(), std::vector<MotionRow>{Motion(3)});
  EXPECT_FALSE(ro->Query("DELETE FROM motions").ok());
}

TEST_F(RunDbTest, GarbageFileIsAClearDataLoss) {
  std::mt19937 rng(7);
  std::string garbage(8192, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  for (const std::string& bytes : {garbage, std::string("not a database at all\n")}) {
    WriteText(Path(), bytes);
    for (Mode mode : {Mode::kReadWrite, Mode::kReadOnly}) {
      const auto db = RunDb::Open(Path(), mode);
      ASSERT_FALSE(db.ok());
      EXPECT_EQ(db.status().code(), StatusCode::kDataLoss);
      EXPECT_TRUE(Contains(db.status().message(), Path() + ": PRAGMA "));
      EXPECT_TRUE(Contains(db.status().message(), "file is not a database"))
          << db.status().message();
    }
  }
}

TEST_F(RunDbTest, DamagedPagesAreADataLoss) {
  {
    auto db = OpenOrDie(Path(), Mode::kReadWrite);
    SeedClips(*db, 100);
    std::vector<BinRow> bins;
    for (int i = 0; i < 3000; ++i) bins.push_back(Bin(i % 300, i / 300, "acquisition", i));
    ASSERT_TRUE(db->UpsertBins(bins).ok());
  }
  auto bytes = ReadFile(Path());
  ASSERT_TRUE(bytes.ok());
  ASSERT_GT(bytes->size(), 16384u);
  for (size_t i = 4096; i < bytes->size(); ++i) (*bytes)[i] = static_cast<char>(0xA5 ^ i);
  WriteText(Path(), *bytes);
  auto db = RunDb::Open(Path(), Mode::kReadOnly);
  const Status status = db.ok() ? db.value()->ListBins().status() : db.status();
  EXPECT_EQ(status.code(), StatusCode::kDataLoss) << status.ToString();
  EXPECT_TRUE(Contains(status.message(), Path() + ": ")) << status.message();
}

TEST_F(RunDbTest, NewerSchemaIsRefused) {
  {
    auto db = OpenOrDie(Path(), Mode::kReadWrite);
    ASSERT_TRUE(db->Query("PRAGMA user_version = 2").ok());
  }
  for (Mode mode : {Mode::kReadWrite, Mode::kReadOnly}) {
    const auto db = RunDb::Open(Path(), mode);
    ASSERT_FALSE(db.ok());
    EXPECT_EQ(db.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_EQ(db.status().message(),
              Path() +
                  ": schema version 2 is newer than this build supports (1); "
                  "use a newer rgmt");
  }
}

TEST_F(RunDbTest, ForeignDatabasesAreRefused) {
  {
    auto db = OpenOrDie(Path(), Mode::kReadWrite);
    ASSERT_TRUE(db->Query("PRAGMA application_id = 1234").ok());
  }
  auto other = RunDb::Open(Path(), Mode::kReadWrite);
  ASSERT_FALSE(other.ok());
  EXPECT_TRUE(Contains(other.status().message(), "not an rgmt run database (application_id"))
      << other.status().message();
  const std::string path = dir_.File("tables.db");
  {
    auto db = OpenOrDie(path, Mode::kReadWrite);
    ASSERT_TRUE(db->Query("PRAGMA user_version = 0").ok());
  }
  auto unversioned = RunDb::Open(path, Mode::kReadWrite);
  ASSERT_FALSE(unversioned.ok());
  EXPECT_EQ(unversioned.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(unversioned.status().message(), "schema objects but user_version 0"))
      << unversioned.status().message();
}

TEST_F(RunDbTest, QueryBindsParametersAndReportsColumnKinds) {
  auto db = OpenOrDie(Path(), Mode::kReadWrite);
  SeedClips(*db, 2);
  auto table = db->Query(
      "SELECT id, name, fps, frames * 2 AS twice, NULL AS missing "
      "FROM motions WHERE name = ?1",
      {"motion_1"});
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  EXPECT_EQ(table->columns, (std::vector<std::string>{"id", "name", "fps", "twice", "missing"}));
  EXPECT_EQ(table->kinds,
            (std::vector<ColumnKind>{ColumnKind::kNumber, ColumnKind::kText, ColumnKind::kNumber,
                                     ColumnKind::kNumber, ColumnKind::kText}));
  ASSERT_EQ(table->rows.size(), 1u);
  EXPECT_EQ(table->rows[0], (std::vector<std::string>{"1", "motion_1", "50.0", "2002", ""}));
  const auto two = db->Query("SELECT 1; SELECT 2");
  EXPECT_EQ(two.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(two.status().message(), "more than one statement"));
  const auto bad = db->Query("SELEKT 1");
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(bad.status().message(), Path() + ": SELEKT 1: near \"SELEKT\""))
      << bad.status().message();
  const auto params = db->Query("SELECT ?1 + ?2", {"1"});
  EXPECT_EQ(params.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(params.status().message(), "takes 2 parameters, got 1"));
}

}  // namespace
}  // namespace rgmt::store
