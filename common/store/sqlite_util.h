// Internal to common/store: the thin layer over the SQLite C API (the only place besides
// the store's .cc files that sees sqlite3.h). Not for use outside common/store.
#ifndef RGMT_COMMON_STORE_SQLITE_UTIL_H_
#define RGMT_COMMON_STORE_SQLITE_UTIL_H_

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "common/util/status.h"

namespace rgmt::store::internal {

// "file:<path, percent-encoded>?mode=ro": the URI that opens `path` read-only.
std::string ReadOnlyUri(const std::string& path);

// The Status for SQLite result `rc`: "<file>: <what>: <sqlite message>". The message is
// sqlite3_errmsg(db) when db is given (call right after the failing call), else
// sqlite3_errstr(rc). Codes: BUSY/LOCKED -> kUnavailable, CORRUPT/NOTADB -> kDataLoss,
// READONLY -> kFailedPrecondition, CONSTRAINT/MISMATCH/RANGE -> kInvalidArgument,
// CANTOPEN -> kNotFound, everything else kInternal.
Status SqliteStatus(int rc, const std::string& file, std::string_view what, sqlite3* db);

// Runs `sql` (one or more statements without parameters) with sqlite3_exec; errors name
// `what`. For pragmas and schema scripts only: never for values.
Status Exec(sqlite3* db, const std::string& file, std::string_view what, const char* sql);

// A prepared statement in use. Parameters are bound in order (Bind* calls), Step() walks
// the result rows, and the destructor resets the statement and clears its bindings so a
// cached statement is ready for the next use. Does not own the statement. Not thread-safe.
class Stmt {
 public:
  // `file` and `label` name the statement in errors ("run.db: INSERT INTO bins: ...");
  // both must outlive this object.
  Stmt(sqlite3_stmt* stmt, const std::string* file, std::string_view label);
  Stmt(Stmt&& other) noexcept;
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt& operator=(Stmt&&) = delete;
  ~Stmt();

  // Bind the next parameter (?1, ?2, ... in order). A failure surfaces at Step().
  Stmt& BindInt(int64_t value);
  Stmt& BindDouble(double value);
  Stmt& BindText(std::string_view value);
  Stmt& BindInt(const std::optional<int64_t>& value);    // NULL when empty
  Stmt& BindDouble(const std::optional<double>& value);  // NULL when empty

  // Steps once: true when a row is ready to read, false when the statement is done.
  StatusOr<bool> Step();
  // Steps to the end, ignoring any rows (for writes).
  Status Run();
  // Rewinds for another execution with new bindings (batch writes).
  void Reset();

  // Column accessors of the current row (0-based).
  int64_t Int(int col) const;
  double Double(int col) const;
  std::string Text(int col) const;  // "" for NULL
  std::optional<int64_t> OptInt(int col) const;
  std::optional<double> OptDouble(int col) const;
  bool IsNull(int col) const;
  bool IsNumber(int col) const;  // an INTEGER or REAL value
  int ColumnCount() const;
  std::string ColumnName(int col) const;
  // The column's declared type ("INTEGER", "REAL", ...), "" for an expression.
  std::string ColumnDeclType(int col) const;

  // The Status for `rc` naming this statement.
  Status Error(int rc) const;
  std::string_view label() const { return label_; }

 private:
  sqlite3_stmt* stmt_;
  const std::string* file_;
  std::string_view label_;
  int next_param_ = 1;
  int bind_rc_ = SQLITE_OK;
};

}  // namespace rgmt::store::internal

#endif  // RGMT_COMMON_STORE_SQLITE_UTIL_H_
