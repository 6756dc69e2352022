// metrics.csv: one row per learner update, one column per scalar.
#ifndef RGMT_COMMON_METRICS_LOG_CSV_LOGGER_H_
#define RGMT_COMMON_METRICS_LOG_CSV_LOGGER_H_

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/util/status.h"

namespace rgmt::metrics_log {

// The file name CsvLogger writes in its run folder.
inline constexpr char kCsvFileName[] = "metrics.csv";

// Column `tag` of RUN/metrics.csv beside its step column, rows in file order; an empty or
// non-numeric cell is NaN and a torn last line (a writer killed mid-row) is skipped.
// Errors: the file's (kNotFound when missing), kNotFound for a column the file lacks.
struct MetricsColumn {
  std::vector<double> steps, values;
};
StatusOr<MetricsColumn> ReadMetricsColumn(const std::string& run_dir, const std::string& tag);

// A CSV file with header `step,wall_time,<tags...>`. The tag columns are fixed by the first
// row written (in that row's order), or on resume by the existing header. Values are
// written with %.9g, wall_time with %.6f; a tag missing from a row leaves its cell empty.
// Every row is flushed. Not thread-safe: use it from one thread (or under a lock).
class CsvLogger {
 public:
  // Opens `run_dir`/metrics.csv, creating the folder and file if missing. An existing
  // non-empty file is resumed: its header is kept and rows are appended; an incomplete last
  // line (a crash mid-write) is cut off with a warning. Errors: kInternal on a file error;
  // kDataLoss if the existing header is not `step,wall_time,<distinct tags>`.
  static StatusOr<std::unique_ptr<CsvLogger>> Open(const std::string& run_dir);

  ~CsvLogger();
  CsvLogger(const CsvLogger&) = delete;
  CsvLogger& operator=(const CsvLogger&) = delete;

  // The file's path.
  const std::string& path() const { return path_; }
  // True if Open found an existing header.
  bool resumed() const { return resumed_; }
  // The tag columns; empty until fixed.
  const std::vector<std::string>& tags() const { return tags_; }

  // Writes and flushes one row; nothing is written on error. The first row fixes the tag
  // columns; after a resume, its set of tags must equal the existing header's.
  // Errors: kInvalidArgument for no values, a repeated tag, a tag that is empty or holds
  // ',', '"', CR or LF, or a tag that is not a column; kFailedPrecondition if the first
  // row's tags differ from a resumed header; kInternal on a write error.
  Status WriteRow(int64_t step, double wall_time,
                  const std::vector<std::pair<std::string, double>>& values);

  // Closes the file; later rows fail with kFailedPrecondition. Closing twice is ok.
  Status Close();

 private:
  CsvLogger(std::string path, std::FILE* file) : path_(std::move(path)), file_(file) {}
  Status SetColumns(const std::vector<std::pair<std::string, double>>& values);

  std::string path_;
  std::FILE* file_;                                // null once closed
  bool resumed_ = false;                           // the header came from the file
  bool checked_ = false;                           // tags_ agreed with a first row
  std::vector<std::string> tags_;                  // tag columns in header order
  std::unordered_map<std::string, size_t> index_;  // tag -> position in tags_
};

}  // namespace rgmt::metrics_log

#endif  // RGMT_COMMON_METRICS_LOG_CSV_LOGGER_H_
