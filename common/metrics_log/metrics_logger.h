// The learner's per-update scalar log: Log every scalar of an update, then Commit(step)
// writes one metrics.csv row and one TensorBoard event per tag in the run folder.
//   auto logger = MetricsLogger::Create({.run_dir = "runs/stage1"});
//   (*logger)->Log("loss/policy", 0.12);
//   (*logger)->Log("reward/mean", 3.4);
//   RGMT_RETURN_IF_ERROR((*logger)->Commit(update));
#ifndef RGMT_COMMON_METRICS_LOG_METRICS_LOGGER_H_
#define RGMT_COMMON_METRICS_LOG_METRICS_LOGGER_H_

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/metrics_log/csv_logger.h"
#include "common/metrics_log/event_writer.h"
#include "common/util/status.h"

namespace rgmt::metrics_log {

struct MetricsLoggerOptions {
  std::string run_dir;         // folder of the event file and metrics.csv; created if missing
  bool tensorboard = true;     // write an events.out.tfevents.* file
  bool csv = true;             // write (or resume) metrics.csv
  bool sync_on_close = false;  // fsync the event file in Close

  // Errors: kInvalidArgument if a writer is enabled and run_dir is empty.
  Status Validate() const;
};

// Accumulates the scalars of the current step and writes them on Commit. Both writers are
// optional; with neither it only accumulates. Thread-safe: every method takes one lock, so
// Log and Commit may come from different threads (a Log racing a Commit lands in that step
// or the next); the learner calls both from its one thread.
class MetricsLogger {
 public:
  // Opens the enabled writers (a new event file; metrics.csv created or resumed, see
  // CsvLogger::Open). Errors: Validate's, EventFileWriter::Create's, CsvLogger::Open's.
  static StatusOr<std::unique_ptr<MetricsLogger>> Create(const MetricsLoggerOptions& options);

  // Sets `tag` to `value` in the current step; logging a tag again in a step replaces its
  // value, keeping its first position. Tags are validated by Commit.
  void Log(std::string_view tag, double value);

  // Writes the current step's scalars as one CSV row and one event per tag (in Log order,
  // value rounded to float), flushes both, and starts an empty step; a step with nothing
  // logged writes nothing. The step is cleared even on error. Both writers are tried; the
  // first error is returned (CsvLogger::WriteRow's, EventFileWriter's, or
  // kFailedPrecondition after Close).
  Status Commit(int64_t step);

  // The number of tags logged in the current step.
  size_t NumPending() const;

  // Paths of the files written ("" for a disabled writer).
  std::string event_file_path() const;
  std::string csv_path() const;

  // Closes both writers (fsync of the event file if sync_on_close); uncommitted scalars are
  // dropped. Later Commits fail with kFailedPrecondition. Closing twice is ok.
  Status Close();

 private:
  explicit MetricsLogger(MetricsLoggerOptions options) : options_(std::move(options)) {}

  const MetricsLoggerOptions options_;
  mutable std::mutex mu_;
  std::unique_ptr<EventFileWriter> events_;                // null if disabled
  std::unique_ptr<CsvLogger> csv_;                         // null if disabled
  std::vector<std::pair<std::string, double>> pending_;    // current step, Log order
  std::unordered_map<std::string, size_t> pending_index_;  // tag -> position in pending_
  bool closed_ = false;
};

}  // namespace rgmt::metrics_log

#endif  // RGMT_COMMON_METRICS_LOG_METRICS_LOGGER_H_
