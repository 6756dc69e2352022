#include "common/store/run_db.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>
#include <utility>

#include "common/store/sqlite_util.h"

namespace rgmt::store {
namespace internal {

void DbCloser::operator()(sqlite3* db) const { sqlite3_close_v2(db); }

void StmtFinalizer::operator()(sqlite3_stmt* stmt) const { sqlite3_finalize(stmt); }

}  // namespace internal

namespace {

using internal::Exec;
using internal::SqliteStatus;

// Sets WAL mode and checks it took (a read-only or in-memory file would refuse it).
Status SetWal(sqlite3* db, const std::string& file) {
  constexpr const char* kSql = "PRAGMA journal_mode = WAL";
  sqlite3_stmt* raw = nullptr;
  int rc = sqlite3_prepare_v2(db, kSql, -1, &raw, nullptr);
  if (rc != SQLITE_OK) return SqliteStatus(rc, file, kSql, db);
  std::unique_ptr<sqlite3_stmt, internal::StmtFinalizer> stmt(raw);
  rc = sqlite3_step(raw);
  if (rc != SQLITE_ROW) return SqliteStatus(rc, file, kSql, db);
  const auto* mode = reinterpret_cast<const char*>(sqlite3_column_text(raw, 0));
  const std::string got = mode != nullptr ? mode : "";
  if (got != "wal") {
    return InternalError(file + ": " + kSql + ": journal mode is '" + got + "', not 'wal'");
  }
  return OkStatus();
}

// True when a declared column type has INTEGER, REAL or NUMERIC affinity.
bool NumericDeclType(std::string type) {
  std::transform(type.begin(), type.end(), type.begin(),
                 [](unsigned char c) { return std::toupper(c); });
  if (type.empty() || type.find("BLOB") != std::string::npos) return false;
  for (const char* text : {"CHAR", "CLOB", "TEXT"}) {
    if (type.find(text) != std::string::npos) return false;
  }
  return true;
}

// Up to 60 characters of `sql` on one line, to name an ad-hoc statement in errors.
std::string QueryLabel(std::string_view sql) {
  std::string label;
  for (char c : sql) {
    if (label.size() >= 60) return label + "...";
    label += std::isspace(static_cast<unsigned char>(c)) ? ' ' : c;
  }
  return label;
}

}  // namespace

RunDb::RunDb(std::string path, Mode mode, DbPtr db)
    : path_(std::move(path)), mode_(mode), db_(std::move(db)) {}

RunDb::~RunDb() = default;

StatusOr<std::unique_ptr<RunDb>> RunDb::Open(const std::string& path, Mode mode) {
  const bool read_only = mode == Mode::kReadOnly;
  std::string name = path;
  int flags = SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_EXRESCODE;
  if (read_only) {
    std::error_code error;
    if (!std::filesystem::exists(path, error)) {
      return NotFoundError(path + ": open read-only: no such file");
    }
    name = internal::ReadOnlyUri(path);
    flags |= SQLITE_OPEN_READONLY | SQLITE_OPEN_URI;
  } else {
    flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(name.c_str(), &raw, flags, nullptr);
  DbPtr db(raw);
  if (rc != SQLITE_OK) {
    return SqliteStatus(rc, path, read_only ? "open read-only" : "open", raw);
  }
  sqlite3_busy_timeout(raw, kBusyTimeoutMs);
  if (read_only) {
    RGMT_RETURN_IF_ERROR(internal::CheckSchema(raw, path));
  } else {
    RGMT_RETURN_IF_ERROR(SetWal(raw, path));
    RGMT_RETURN_IF_ERROR(Exec(raw, path, "PRAGMA synchronous", "PRAGMA synchronous = NORMAL"));
    RGMT_RETURN_IF_ERROR(Exec(raw, path, "PRAGMA foreign_keys", "PRAGMA foreign_keys = ON"));
    RGMT_RETURN_IF_ERROR(internal::Migrate(raw, path));
  }
  return std::unique_ptr<RunDb>(new RunDb(path, mode, std::move(db)));
}

StatusOr<int> RunDb::SchemaVersion() { return internal::ReadSchemaVersion(db_.get(), path_); }

Status RunDb::CheckWritable(std::string_view label) const {
  if (mode_ == Mode::kReadWrite) return OkStatus();
  return FailedPreconditionError(path_ + ": " + std::string(label) + ": database opened read-only");
}

Status RunDb::InTransaction(const std::function<Status()>& body) {
  RGMT_RETURN_IF_ERROR(CheckWritable("BEGIN IMMEDIATE"));
  const bool outer = transaction_depth_ == 0;
  const std::string savepoint = "rgmt_" + std::to_string(transaction_depth_);
  const std::string begin = outer ? "BEGIN IMMEDIATE" : "SAVEPOINT " + savepoint;
  RGMT_RETURN_IF_ERROR(Exec(db_.get(), path_, begin, begin.c_str()));
  ++transaction_depth_;
  Status status = body();
  --transaction_depth_;
  if (status.ok()) {
    const std::string commit = outer ? "COMMIT" : "RELEASE " + savepoint;
    status = Exec(db_.get(), path_, commit, commit.c_str());
    if (status.ok()) return status;
  }
  const std::string rollback =
      outer ? "ROLLBACK" : "ROLLBACK TO " + savepoint + "; RELEASE " + savepoint;
  sqlite3_exec(db_.get(), rollback.c_str(), nullptr, nullptr, nullptr);
  return status;
}

Status RunDb::WriteBatch(std::string_view label, size_t n,
                         const std::function<Status(size_t)>& write) {
  RGMT_RETURN_IF_ERROR(CheckWritable(label));
  return InTransaction([&]() -> Status {
    for (size_t i = 0; i < n; ++i) RGMT_RETURN_IF_ERROR(write(i));
    return OkStatus();
  });
}

StatusOr<internal::Stmt> RunDb::Prepare(std::string_view label, const char* sql) {
  auto it = statements_.find(sql);
  if (it == statements_.end()) {
    sqlite3_stmt* raw = nullptr;
    const int rc = sqlite3_prepare_v3(db_.get(), sql, -1, SQLITE_PREPARE_PERSISTENT, &raw, nullptr);
    StmtPtr stmt(raw);
    if (rc != SQLITE_OK) return SqliteStatus(rc, path_, label, db_.get());
    it = statements_.emplace(sql, std::move(stmt)).first;
  }
  return internal::Stmt(it->second.get(), &path_, label);
}

Status RunDb::CheckIntegrity() {
  StatusOr<Table> check = Query("PRAGMA quick_check");
  if (!check.ok()) {
    return Status(StatusCode::kDataLoss, path_ + ": damaged: " + check.status().message());
  }
  if (check->rows.empty() || check->rows[0].empty()) {
    return Status(StatusCode::kDataLoss, path_ + ": damaged: quick_check gave no answer");
  }
  if (check->rows[0][0] != "ok") {
    std::string first = check->rows[0][0];
    for (char& c : first) c = c == '\n' ? ' ' : c;
    return Status(StatusCode::kDataLoss, path_ + ": damaged (SQLite quick_check): " + first);
  }
  return OkStatus();
}

StatusOr<Table> RunDb::Query(std::string_view sql, const std::vector<std::string>& params) {
  const std::string label = QueryLabel(sql);
  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  const int rc =
      sqlite3_prepare_v2(db_.get(), sql.data(), static_cast<int>(sql.size()), &raw, &tail);
  StmtPtr owned(raw);
  if (rc != SQLITE_OK) {
    const Status error = SqliteStatus(rc, path_, label, db_.get());
    return Status((rc & 0xff) == SQLITE_ERROR ? StatusCode::kInvalidArgument : error.code(),
                  error.message());
  }
  if (raw == nullptr) return InvalidArgumentError(path_ + ": query: empty statement");
  const std::string_view rest(tail, sql.data() + sql.size() - tail);
  if (rest.find_first_not_of(" \t\r\n;") != std::string_view::npos) {
    return InvalidArgumentError(path_ + ": " + label + ": holds more than one statement");
  }
  const int expected = sqlite3_bind_parameter_count(raw);
  if (expected != static_cast<int>(params.size())) {
    return InvalidArgumentError(path_ + ": " + label + ": takes " + std::to_string(expected) +
                                " parameters, got " + std::to_string(params.size()));
  }
  internal::Stmt stmt(raw, &path_, label);
  for (const auto& param : params) stmt.BindText(param);
  Table table;
  const int ncols = stmt.ColumnCount();
  std::vector<bool> declared(ncols), all_numbers(ncols, true), any_value(ncols, false);
  for (int c = 0; c < ncols; ++c) {
    table.columns.push_back(stmt.ColumnName(c));
    declared[c] = NumericDeclType(stmt.ColumnDeclType(c));
  }
  while (true) {
    RGMT_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    std::vector<std::string> cells;
    for (int c = 0; c < ncols; ++c) {
      cells.push_back(stmt.Text(c));
      if (stmt.IsNull(c)) continue;
      any_value[c] = true;
      if (!stmt.IsNumber(c)) all_numbers[c] = false;
    }
    table.rows.push_back(std::move(cells));
  }
  for (int c = 0; c < ncols; ++c) {
    const bool number = declared[c] || (any_value[c] && all_numbers[c]);
    table.kinds.push_back(number ? ColumnKind::kNumber : ColumnKind::kText);
  }
  return table;
}

}  // namespace rgmt::store
