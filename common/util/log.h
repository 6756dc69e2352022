// Leveled, timestamped logging to stderr. Thread-safe: each line is written whole.
//   RGMT_LOG(INFO) << "iteration " << it << " done";
#ifndef RGMT_COMMON_UTIL_LOG_H_
#define RGMT_COMMON_UTIL_LOG_H_

#include <sstream>
#include <string>

namespace rgmt {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

// Lines below `level` are dropped. Default kInfo, or RGMT_LOG_LEVEL=debug|info|warning|error.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
// Parses "debug", "info", "warning" ("warn") or "error"; false if unknown.
bool ParseLogLevel(const std::string& name, LogLevel* level);
// A tag printed on each line (e.g. "actor-3"); empty by default.
void SetLogTag(const std::string& tag);

namespace internal {
class LogLine {
 public:
  LogLine(LogLevel level, const char* file, int line);
  ~LogLine();
  std::ostream& stream() { return stream_; }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};
}  // namespace internal

}  // namespace rgmt

#define RGMT_LOG_LEVEL_DEBUG ::rgmt::LogLevel::kDebug
#define RGMT_LOG_LEVEL_INFO ::rgmt::LogLevel::kInfo
#define RGMT_LOG_LEVEL_WARNING ::rgmt::LogLevel::kWarning
#define RGMT_LOG_LEVEL_ERROR ::rgmt::LogLevel::kError

#define RGMT_LOG(severity)                                 \
  if (RGMT_LOG_LEVEL_##severity < ::rgmt::GetLogLevel()) { \
  } else                                                   \
    ::rgmt::internal::LogLine(RGMT_LOG_LEVEL_##severity, __FILE__, __LINE__).stream()

#endif  // RGMT_COMMON_UTIL_LOG_H_
