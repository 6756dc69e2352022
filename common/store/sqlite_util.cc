#include "common/store/sqlite_util.h"

#include <cerrno>
#include <cstring>
#include <string>

namespace rgmt::store::internal {
namespace {

// `errno` is the OS error behind an SQLITE_IOERR (sqlite3_system_errno), or 0.
StatusCode CodeFor(int rc, int errno_value = 0) {
  // A write the OS refused for space: SQLite says SQLITE_FULL for ENOSPC only, and
  // SQLITE_IOERR_WRITE for a quota (EDQUOT) or a file size limit (EFBIG).
  if ((rc & 0xff) == SQLITE_IOERR &&
      (errno_value == ENOSPC || errno_value == EDQUOT || errno_value == EFBIG)) {
    return StatusCode::kResourceExhausted;
  }
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return StatusCode::kUnavailable;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return StatusCode::kDataLoss;
    case SQLITE_READONLY:
      return StatusCode::kFailedPrecondition;
    case SQLITE_CONSTRAINT:
    case SQLITE_MISMATCH:
    case SQLITE_RANGE:
      return StatusCode::kInvalidArgument;
    case SQLITE_CANTOPEN:
      return StatusCode::kNotFound;
    case SQLITE_FULL:
      return StatusCode::kResourceExhausted;
    default:
      return StatusCode::kInternal;
  }
}

bool IsUnreservedUriChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '.' || c == '_' || c == '~' || c == '/';
}

}  // namespace

std::string ReadOnlyUri(const std::string& path) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string uri = "file:";
  for (char c : path) {
    if (IsUnreservedUriChar(c)) {
      uri += c;
    } else {
      const auto byte = static_cast<unsigned char>(c);
      uri += '%';
      uri += kHex[byte >> 4];
      uri += kHex[byte & 0xf];
    }
  }
  return uri + "?mode=ro";
}

Status SqliteStatus(int rc, const std::string& file, std::string_view what, sqlite3* db) {
  std::string message = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  if ((rc & 0xff) == SQLITE_NOTADB) message += " (corrupted, or not an SQLite file)";
  const int os_error = db != nullptr ? sqlite3_system_errno(db) : 0;
  if ((rc & 0xff) == SQLITE_IOERR && os_error != 0)
    message += std::string(" (") + std::strerror(os_error) + ")";
  return Status(CodeFor(rc, os_error), file + ": " + std::string(what) + ": " + message);
}

Status Exec(sqlite3* db, const std::string& file, std::string_view what, const char* sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &error);
  if (rc == SQLITE_OK) return OkStatus();
  std::string message = error != nullptr ? error : sqlite3_errstr(rc);
  sqlite3_free(error);
  if ((rc & 0xff) == SQLITE_NOTADB) message += " (corrupted, or not an SQLite file)";
  const int os_error = sqlite3_system_errno(db);
  if ((rc & 0xff) == SQLITE_IOERR && os_error != 0)
    message += std::string(" (") + std::strerror(os_error) + ")";
  return Status(CodeFor(rc, os_error), file + ": " + std::string(what) + ": " + message);
}

Stmt::Stmt(sqlite3_stmt* stmt, const std::string* file, std::string_view label)
    : stmt_(stmt), file_(file), label_(label) {}

Stmt::Stmt(Stmt&& other) noexcept
    : stmt_(other.stmt_),
      file_(other.file_),
      label_(other.label_),
      next_param_(other.next_param_),
      bind_rc_(other.bind_rc_) {
  other.stmt_ = nullptr;
}

Stmt::~Stmt() {
  if (stmt_ == nullptr) return;
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

Stmt& Stmt::BindInt(int64_t value) {
  const int rc = sqlite3_bind_int64(stmt_, next_param_++, value);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  return *this;
}

Stmt& Stmt::BindDouble(double value) {
  const int rc = sqlite3_bind_double(stmt_, next_param_++, value);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  return *this;
}

Stmt& Stmt::BindText(std::string_view value) {
  const int rc = sqlite3_bind_text64(stmt_, next_param_++, value.data(), value.size(),
                                     SQLITE_TRANSIENT, SQLITE_UTF8);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  return *this;
}

Stmt& Stmt::BindInt(const std::optional<int64_t>& value) {
  if (value) return BindInt(*value);
  const int rc = sqlite3_bind_null(stmt_, next_param_++);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  return *this;
}

Stmt& Stmt::BindDouble(const std::optional<double>& value) {
  if (value) return BindDouble(*value);
  const int rc = sqlite3_bind_null(stmt_, next_param_++);
  if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  return *this;
}

StatusOr<bool> Stmt::Step() {
  if (bind_rc_ != SQLITE_OK) {
    return SqliteStatus(bind_rc_, *file_, std::string(label_) + ": bind", nullptr);
  }
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return Error(rc);
}

Status Stmt::Run() {
  while (true) {
    RGMT_ASSIGN_OR_RETURN(const bool row, Step());
    if (!row) return OkStatus();
  }
}

void Stmt::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  next_param_ = 1;
  bind_rc_ = SQLITE_OK;
}

int64_t Stmt::Int(int col) const { return sqlite3_column_int64(stmt_, col); }

double Stmt::Double(int col) const { return sqlite3_column_double(stmt_, col); }

std::string Stmt::Text(int col) const {
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
  if (text == nullptr) return "";
  return std::string(text, sqlite3_column_bytes(stmt_, col));
}

std::optional<int64_t> Stmt::OptInt(int col) const {
  if (IsNull(col)) return std::nullopt;
  return Int(col);
}

std::optional<double> Stmt::OptDouble(int col) const {
  if (IsNull(col)) return std::nullopt;
  return Double(col);
}

bool Stmt::IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

bool Stmt::IsNumber(int col) const {
  const int type = sqlite3_column_type(stmt_, col);
  return type == SQLITE_INTEGER || type == SQLITE_FLOAT;
}

int Stmt::ColumnCount() const { return sqlite3_column_count(stmt_); }

std::string Stmt::ColumnName(int col) const {
  const char* name = sqlite3_column_name(stmt_, col);
  return name != nullptr ? name : "";
}

std::string Stmt::ColumnDeclType(int col) const {
  const char* type = sqlite3_column_decltype(stmt_, col);
  return type != nullptr ? type : "";
}

Status Stmt::Error(int rc) const {
  return SqliteStatus(rc, *file_, label_, sqlite3_db_handle(stmt_));
}

}  // namespace rgmt::store::internal
