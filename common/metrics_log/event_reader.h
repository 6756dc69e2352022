// Reads TensorBoard event files (ours or TensorFlow's) back into scalar records: used by
// tests and by the HTML report.
#ifndef RGMT_COMMON_METRICS_LOG_EVENT_READER_H_
#define RGMT_COMMON_METRICS_LOG_EVENT_READER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/util/status.h"

namespace rgmt::metrics_log {

// One scalar of one event.
struct ScalarEvent {
  std::string tag;         // curve name
  int64_t step = 0;        // the event's step
  float value = 0.0f;      // the summary value's simple_value
  double wall_time = 0.0;  // the event's wall_time, seconds since the Unix epoch
};

// What one event file holds.
struct EventFileContents {
  std::string file_version;          // of the first event that has one ("" if none)
  std::vector<ScalarEvent> scalars;  // in file order; values without simple_value skipped
  int64_t num_events = 0;            // whole, valid records read
  // ok, or (only with allow_truncated_tail) the kDataLoss naming the file and byte offset
  // at which the file ends inside a record; everything before that offset is above.
  Status truncation;
};

struct ReadEventFileOptions {
  // A file that ends inside a record (its writer crashed or is mid-write) is read up to the
  // last whole record, with `truncation` set, instead of failing.
  bool allow_truncated_tail = false;
};

// Reads every record of the event file `path`, verifying both CRCs of each.
// Errors: kNotFound / kInternal from reading the file; kDataLoss "PATH: byte offset N: ..."
// for a CRC mismatch, a record that is not an Event, or (unless allow_truncated_tail) a
// truncated record. Thread-safe.
StatusOr<EventFileContents> ReadEventFile(const std::string& path,
                                          const ReadEventFileOptions& options = {});

// Returns the paths of the event files (names containing "tfevents") directly in
// `run_dir`, sorted by name (for our writer: by creation second). Errors: kNotFound if
// `run_dir` is not a folder, kInternal on a listing error.
StatusOr<std::vector<std::string>> ListEventFiles(const std::string& run_dir);

}  // namespace rgmt::metrics_log

#endif  // RGMT_COMMON_METRICS_LOG_EVENT_READER_H_
