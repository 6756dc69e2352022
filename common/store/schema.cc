#include "common/store/schema.h"

#include <cstdio>
#include <iterator>
#include <string>

#include "common/store/sqlite_util.h"

namespace rgmt::store::internal {
namespace {

// Migration k (1-based) takes the schema from version k-1 to k. Append only: a released
// script never changes.
constexpr const char* kMigrations[] = {
    // 0 -> 1: the tables of DESIGN.md section 7.
    R"sql(
CREATE TABLE runs (
  run_id TEXT PRIMARY KEY NOT NULL,
  created REAL NOT NULL,
  config TEXT NOT NULL,
  stage INTEGER NOT NULL,
  variant TEXT NOT NULL
);
CREATE TABLE motions (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  source TEXT NOT NULL,
  fps REAL NOT NULL,
  frames INTEGER NOT NULL
);
CREATE TABLE clips (
  id INTEGER PRIMARY KEY,
  motion_id INTEGER NOT NULL REFERENCES motions (id),
  clip_index INTEGER NOT NULL,
  start_frame INTEGER NOT NULL,
  frames INTEGER NOT NULL,
  clip_set TEXT NOT NULL DEFAULT 'unassigned'
      CHECK (clip_set IN ('unassigned', 'mastered', 'challenging')),
  completion_rate REAL,
  evaluated_policy_version INTEGER,
  role TEXT NOT NULL DEFAULT '',
  UNIQUE (motion_id, clip_index)
);
CREATE TABLE bins (
  clip_id INTEGER NOT NULL REFERENCES clips (id),
  bin_index INTEGER NOT NULL,
  global_bin INTEGER NOT NULL,
  role TEXT NOT NULL,
  ema REAL NOT NULL,
  visits INTEGER NOT NULL,
  failures INTEGER NOT NULL,
  probability REAL NOT NULL,
  updated REAL NOT NULL,
  PRIMARY KEY (role, clip_id, bin_index)
) WITHOUT ROWID;
CREATE INDEX bins_by_global_bin ON bins (role, global_bin);
CREATE TABLE actors (
  actor_id TEXT PRIMARY KEY NOT NULL,
  host TEXT NOT NULL,
  pid INTEGER NOT NULL,
  role_summary TEXT NOT NULL,
  envs INTEGER NOT NULL,
  first_seen REAL NOT NULL,
  last_heartbeat REAL NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('alive', 'lost', 'stopped')),
  policy_version INTEGER NOT NULL
);
CREATE TABLE iterations (
  iteration INTEGER PRIMARY KEY,
  wall_time REAL NOT NULL,
  samples INTEGER NOT NULL,
  samples_per_s REAL NOT NULL,
  policy_loss REAL NOT NULL,
  value_loss REAL NOT NULL,
  entropy REAL NOT NULL,
  kl REAL NOT NULL,
  lr REAL NOT NULL,
  clip_fraction REAL NOT NULL,
  explained_variance REAL NOT NULL,
  mean_episode_length REAL,
  mean_return REAL,
  success_rate REAL,
  rho REAL,
  rho_bar REAL,
  lambda_con REAL,
  l_con REAL,
  acquisition_samples INTEGER,
  consolidation_samples INTEGER,
  generalist_success REAL,
  specialist_success REAL,
  generalist_mpjpe REAL,
  specialist_mpjpe REAL
);
)sql",
};
static_assert(std::size(kMigrations) == kSchemaVersion, "one migration script per schema version");

StatusOr<int64_t> ReadInt(sqlite3* db, const std::string& file, const char* sql) {
  sqlite3_stmt* raw = nullptr;
  int rc = sqlite3_prepare_v2(db, sql, -1, &raw, nullptr);
  if (rc != SQLITE_OK) return SqliteStatus(rc, file, sql, db);
  rc = sqlite3_step(raw);
  int64_t value = 0;
  if (rc == SQLITE_ROW) value = sqlite3_column_int64(raw, 0);
  Status status =
      (rc == SQLITE_ROW || rc == SQLITE_DONE) ? OkStatus() : SqliteStatus(rc, file, sql, db);
  sqlite3_finalize(raw);
  if (!status.ok()) return status;
  return value;
}

std::string Hex(int64_t value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "0x%08llx",
                static_cast<unsigned long long>(static_cast<uint32_t>(value)));
  return buffer;
}

// Checks application_id and the version against this build; `version` is user_version.
Status CheckOwnerAndVersion(sqlite3* db, const std::string& file, int64_t version) {
  RGMT_ASSIGN_OR_RETURN(const int64_t app_id, ReadInt(db, file, "PRAGMA application_id"));
  if (app_id != 0 && app_id != kApplicationId) {
    return FailedPreconditionError(file + ": not an rgmt run database (application_id " +
                                   Hex(app_id) + ", expected " + Hex(kApplicationId) + ")");
  }
  if (version > kSchemaVersion) {
    return FailedPreconditionError(file + ": schema version " + std::to_string(version) +
                                   " is newer than this build supports (" +
                                   std::to_string(kSchemaVersion) + "); use a newer rgmt");
  }
  if (version == 0) {
    RGMT_ASSIGN_OR_RETURN(const int64_t objects,
                          ReadInt(db, file, "SELECT count(*) FROM sqlite_master"));
    if (objects != 0) {
      return FailedPreconditionError(file + ": not an rgmt run database (" +
                                     std::to_string(objects) +
                                     " schema objects but user_version 0)");
    }
  }
  return OkStatus();
}

Status MigrateLocked(sqlite3* db, const std::string& file) {
  RGMT_ASSIGN_OR_RETURN(const int64_t version, ReadInt(db, file, "PRAGMA user_version"));
  RGMT_RETURN_IF_ERROR(CheckOwnerAndVersion(db, file, version));
  for (int64_t from = version; from < kSchemaVersion; ++from) {
    const std::string what =
        "migrate schema " + std::to_string(from) + " -> " + std::to_string(from + 1);
    RGMT_RETURN_IF_ERROR(Exec(db, file, what, kMigrations[from]));
  }
  if (version == kSchemaVersion) return OkStatus();
  const std::string pragmas = "PRAGMA application_id = " + std::to_string(kApplicationId) +
                              "; PRAGMA user_version = " + std::to_string(kSchemaVersion);
  return Exec(db, file, "PRAGMA user_version", pragmas.c_str());
}

}  // namespace

StatusOr<int> ReadSchemaVersion(sqlite3* db, const std::string& file) {
  RGMT_ASSIGN_OR_RETURN(const int64_t version, ReadInt(db, file, "PRAGMA user_version"));
  return static_cast<int>(version);
}

Status Migrate(sqlite3* db, const std::string& file) {
  // The common case, a current schema, takes no write lock.
  RGMT_ASSIGN_OR_RETURN(const int64_t version, ReadInt(db, file, "PRAGMA user_version"));
  if (version == kSchemaVersion) return CheckOwnerAndVersion(db, file, version);
  RGMT_RETURN_IF_ERROR(Exec(db, file, "BEGIN IMMEDIATE", "BEGIN IMMEDIATE"));
  Status status = MigrateLocked(db, file);
  if (status.ok()) status = Exec(db, file, "COMMIT", "COMMIT");
  if (!status.ok()) sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
  return status;
}

Status CheckSchema(sqlite3* db, const std::string& file) {
  RGMT_ASSIGN_OR_RETURN(const int64_t version, ReadInt(db, file, "PRAGMA user_version"));
  RGMT_RETURN_IF_ERROR(CheckOwnerAndVersion(db, file, version));
  if (version == 0) {
    return FailedPreconditionError(file +
                                   ": not initialised (schema version 0); the "
                                   "coordinator creates the schema when it opens the run");
  }
  if (version < kSchemaVersion) {
    return FailedPreconditionError(file + ": schema version " + std::to_string(version) +
                                   " is older than " + std::to_string(kSchemaVersion) +
                                   "; open it read-write once (the coordinator) to migrate");
  }
  return OkStatus();
}

}  // namespace rgmt::store::internal
