// The run database's schema and its migrations. The version lives in PRAGMA user_version,
// the file's owner in PRAGMA application_id; version k is reached from k-1 by the k-th
// migration script, so a database of any older version is brought up to date on open.
#ifndef RGMT_COMMON_STORE_SCHEMA_H_
#define RGMT_COMMON_STORE_SCHEMA_H_

#include <cstdint>
#include <string>

#include "common/util/status.h"

struct sqlite3;

namespace rgmt::store {

// The schema version this build writes and reads.
inline constexpr int kSchemaVersion = 1;

// PRAGMA application_id of a run database: "RGMT" in ASCII.
inline constexpr int32_t kApplicationId = 0x52474D54;

namespace internal {

// Brings `db` (opened read-write, no transaction open) to kSchemaVersion inside one
// BEGIN IMMEDIATE transaction, so concurrent openers migrate once. Errors: kFailedPrecondition
// when the file holds a newer schema or another application's database; SQLite errors
// name `file` and the step.
Status Migrate(sqlite3* db, const std::string& file);

// Checks that `db` (opened read-only) is a run database of exactly kSchemaVersion.
// kFailedPrecondition for an uninitialised, older, newer or foreign database.
Status CheckSchema(sqlite3* db, const std::string& file);

// Reads PRAGMA user_version.
StatusOr<int> ReadSchemaVersion(sqlite3* db, const std::string& file);

}  // namespace internal
}  // namespace rgmt::store

#endif  // RGMT_COMMON_STORE_SCHEMA_H_
