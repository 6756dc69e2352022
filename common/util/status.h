// Status and StatusOr: how every library reports an expected failure (a file, a config, a
// message, a database). Messages follow docs/STYLE: where, what, the value and the rule,
// e.g. "configs/stage1.textproto:12: ppo.num_mini_batches (0) must be >= 1".
#ifndef RGMT_COMMON_UTIL_STATUS_H_
#define RGMT_COMMON_UTIL_STATUS_H_

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <variant>

namespace rgmt {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // bad input: a file, a flag, a config value, a message
  kNotFound,            // a file, a table row, a name
  kFailedPrecondition,  // the system is not in the state the call needs
  kDataLoss,            // a truncated or corrupted file or message
  kUnavailable,         // a peer, a bus, a database that is not there now
  kDeadlineExceeded,    // a wait ran out
  kInternal,            // a library (MuJoCo, Fast DDS, SQLite) failed
  kCancelled,           // a stop was requested
  kResourceExhausted,   // no space left on a disk (ENOSPC, EDQUOT, EFBIG, SQLITE_FULL)
  kAborted,             // a peer the work needs was there and is gone: it cannot go on
};

// Returns the lowercase name of `code` ("invalid argument").
const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid argument: motions/walk.csv:311: column 9 is NaN".
  std::string ToString() const;
  // Returns a copy whose message is "prefix: message" (no-op on ok).
  Status WithPrefix(const std::string& prefix) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status OkStatus() { return Status(); }
inline Status InvalidArgumentError(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status NotFoundError(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status FailedPreconditionError(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status DataLossError(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status UnavailableError(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status DeadlineExceededError(std::string m) {
  return {StatusCode::kDeadlineExceeded, std::move(m)};
}
inline Status InternalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }
inline Status CancelledError(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }
inline Status ResourceExhaustedError(std::string m) {
  return {StatusCode::kResourceExhausted, std::move(m)};
}
inline Status AbortedError(std::string m) { return {StatusCode::kAborted, std::move(m)}; }

// A value or the Status saying why there is none. Accessing the value of an error aborts.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(const T& value) : value_(value) {}             // NOLINT: implicit by design
  StatusOr(T&& value) : value_(std::move(value)) {}       // NOLINT
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT
    if (status_.ok()) {
      std::fprintf(stderr, "StatusOr constructed from an ok Status without a value\n");
      std::abort();
    }
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  const T& value() const& {
    CheckValue();
    return *value_;
  }
  T& value() & {
    CheckValue();
    return *value_;
  }
  T&& value() && {
    CheckValue();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  void CheckValue() const {
    if (!value_) {
      std::fprintf(stderr, "StatusOr::value() on error: %s\n", status_.ToString().c_str());
      std::abort();
    }
  }
  Status status_;
  std::optional<T> value_;
};

namespace internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* func, const char* cond,
                              const std::string& detail);
// Collects the streamed detail of a failed RGMT_CHECK and aborts in its destructor.
class CheckMessage {
 public:
  CheckMessage(const char* file, int line, const char* func, const char* cond)
      : file_(file), line_(line), func_(func), cond_(cond) {}
  [[noreturn]] ~CheckMessage() { CheckFailed(file_, line_, func_, cond_, stream_.str()); }
  std::ostream& stream() { return stream_; }

 private:
  const char* file_;
  int line_;
  const char* func_;
  const char* cond_;
  std::ostringstream stream_;
};
struct Voidify {
  void operator&(std::ostream&) {}
};
}  // namespace internal

}  // namespace rgmt

#define RGMT_STATUS_CONCAT_INNER(a, b) a##b
#define RGMT_STATUS_CONCAT(a, b) RGMT_STATUS_CONCAT_INNER(a, b)

// Returns from the enclosing function if `expr` (a Status) is not ok.
#define RGMT_RETURN_IF_ERROR(expr)               \
  do {                                           \
    ::rgmt::Status rgmt_status_ = (expr);        \
    if (!rgmt_status_.ok()) return rgmt_status_; \
  } while (false)

// `lhs = value of expr (a StatusOr)`, or returns its Status.
#define RGMT_ASSIGN_OR_RETURN(lhs, expr) \
  RGMT_ASSIGN_OR_RETURN_IMPL(RGMT_STATUS_CONCAT(rgmt_statusor_, __LINE__), lhs, expr)
#define RGMT_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()

// Programmer errors (shape mismatch, broken invariant) abort, naming function and values:
//   RGMT_CHECK(x.rows() == n) << "rows " << x.rows() << " != " << n;
#define RGMT_CHECK(cond)                 \
  (cond) ? (void)0                       \
         : ::rgmt::internal::Voidify() & \
               ::rgmt::internal::CheckMessage(__FILE__, __LINE__, __func__, #cond).stream()

#endif  // RGMT_COMMON_UTIL_STATUS_H_
