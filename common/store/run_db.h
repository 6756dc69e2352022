// The run database (DESIGN.md sections 2 and 7): one SQLite file per run, owned and written
// by the coordinator, read by `rgmt stats` while the run is live.
//
//   RGMT_ASSIGN_OR_RETURN(auto db, RunDb::Open("runs/r1/run.db", Mode::kReadWrite));
//   RGMT_RETURN_IF_ERROR(db->UpsertBins(bins));  // thousands of rows, one transaction
//
// The file is in WAL journal mode with synchronous=NORMAL and a busy timeout, so one writer
// and any number of readers (threads or processes, each with its own RunDb) do not fail on
// SQLITE_BUSY under normal load; every read is one statement and sees one consistent
// snapshot. A RunDb is not thread-safe: use one per thread.
#ifndef RGMT_COMMON_STORE_RUN_DB_H_
#define RGMT_COMMON_STORE_RUN_DB_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "common/store/format.h"
#include "common/store/rows.h"
#include "common/store/schema.h"
#include "common/util/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace rgmt::store {

namespace internal {
class Stmt;
struct DbCloser {
  void operator()(sqlite3* db) const;
};
struct StmtFinalizer {
  void operator()(sqlite3_stmt* stmt) const;
};
}  // namespace internal

enum class Mode {
  kReadWrite,  // creates the file and the schema if missing, migrates an older schema
  kReadOnly,   // SQLITE_OPEN_READONLY + "?mode=ro": never writes, safe beside a live run
};

// How long a statement waits for a lock before failing with kUnavailable.
inline constexpr int kBusyTimeoutMs = 5000;

class RunDb {
 public:
  // Opens the run database at `path`. Errors name the file: kNotFound (read-only and no
  // such file), kDataLoss (not an SQLite file, corrupted), kFailedPrecondition (a newer
  // schema than kSchemaVersion, another application's database, read-only on an
  // uninitialised or older schema), kUnavailable (locked past kBusyTimeoutMs).
  static StatusOr<std::unique_ptr<RunDb>> Open(const std::string& path, Mode mode);

  ~RunDb();
  RunDb(const RunDb&) = delete;
  RunDb& operator=(const RunDb&) = delete;

  const std::string& path() const { return path_; }
  Mode mode() const { return mode_; }
  // PRAGMA user_version of the file (kSchemaVersion once open).
  StatusOr<int> SchemaVersion();

  // Runs `body` in one BEGIN IMMEDIATE ... COMMIT transaction; rolls back if `body` or the
  // commit fails and returns that Status. Calls inside `body` (batch writes included) join
  // this transaction. kFailedPrecondition on a read-only handle.
  Status InTransaction(const std::function<Status()>& body);

  // Writes insert a row or update every column of the row with the same key; a vector is
  // written in one transaction (all or nothing). On a read-only handle they return
  // kFailedPrecondition "<path>: <statement>: database opened read-only". Constraint
  // violations (unknown motion_id, duplicate name) are kInvalidArgument.

  // runs, keyed by run_id.
  Status UpsertRun(const RunRow& run);
  // Every run, oldest first.
  StatusOr<std::vector<RunRow>> ListRuns();

  // motions, keyed by id.
  Status UpsertMotions(const std::vector<MotionRow>& motions);
  // Every motion by id.
  StatusOr<std::vector<MotionRow>> ListMotions();

  // clips, keyed by id; motion_id must name a stored motion.
  Status UpsertClips(const std::vector<ClipRow>& clips);
  // Every clip by id, or only those in `set`.
  StatusOr<std::vector<ClipRow>> ListClips();
  StatusOr<std::vector<ClipRow>> ListClips(ClipSet set);

  // bins, keyed by (role, clip_id, bin_index); clip_id must name a stored clip.
  Status UpsertBins(const std::vector<BinRow>& bins);
  // Every bin, by role then global_bin; or one role's bins by global_bin.
  StatusOr<std::vector<BinRow>> ListBins();
  StatusOr<std::vector<BinRow>> ListBins(std::string_view role);

  // actors, keyed by actor_id.
  Status UpsertActor(const ActorRow& actor);
  Status UpsertActors(const std::vector<ActorRow>& actors);
  // Every actor by actor_id.
  StatusOr<std::vector<ActorRow>> ListActors();

  // iterations, keyed by iteration (a resumed learner may rewrite an iteration).
  Status UpsertIteration(const IterationRow& iteration);
  // Up to `limit` iterations (all if limit < 0) with iteration >= `from`, ascending.
  StatusOr<std::vector<IterationRow>> ListIterations(int64_t from = 0, int64_t limit = -1);
  // The highest iteration, or nullopt when there is none.
  StatusOr<std::optional<IterationRow>> LastIteration();

  // SQLite's PRAGMA quick_check over the whole file (every page's b-tree structure, record
  // bounds, CHECK and NOT NULL constraints; not the indexes' agreement with their tables):
  // kDataLoss naming the file and the first problem when it fails. O(file size): for
  // readers that answer a person (rgmt stats, rgmt report), before any query. A value
  // changed inside an intact record is not found: SQLite keeps no checksums.
  Status CheckIntegrity();

  // Runs one ad-hoc SQL statement with `params` bound to ?1, ?2, ... as text and returns
  // its result, NULL as "" (for `rgmt stats --sql` and inspection; not cached). A column
  // is kNumber when declared INTEGER/REAL/NUMERIC or when every non-NULL value is a number.
  // kInvalidArgument for SQL that does not parse or holds more than one statement; writes
  // on a read-only handle fail with SQLite's "attempt to write a readonly database".
  StatusOr<Table> Query(std::string_view sql, const std::vector<std::string>& params = {});

 private:
  using DbPtr = std::unique_ptr<sqlite3, internal::DbCloser>;
  using StmtPtr = std::unique_ptr<sqlite3_stmt, internal::StmtFinalizer>;

  RunDb(std::string path, Mode mode, DbPtr db);

  // The cached statement for `sql`, prepared on first use; `label` (e.g. "INSERT INTO
  // bins") names it in errors. Both must be string literals (they are kept by reference).
  StatusOr<internal::Stmt> Prepare(std::string_view label, const char* sql);
  // kFailedPrecondition naming `label` when the handle is read-only.
  Status CheckWritable(std::string_view label) const;
  // Runs `write(i)` for i in [0, n) in one transaction (or the open one).
  Status WriteBatch(std::string_view label, size_t n, const std::function<Status(size_t)>& write);

  std::string path_;
  Mode mode_;
  DbPtr db_;
  // Declared after db_ so statements are finalized before the connection closes.
  std::unordered_map<std::string_view, StmtPtr> statements_;
  int transaction_depth_ = 0;
};

}  // namespace rgmt::store

#endif  // RGMT_COMMON_STORE_RUN_DB_H_
