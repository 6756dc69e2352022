// Writes TensorBoard event files: `tensorboard --logdir RUN_DIR` shows every scalar.
#ifndef RGMT_COMMON_METRICS_LOG_EVENT_WRITER_H_
#define RGMT_COMMON_METRICS_LOG_EVENT_WRITER_H_

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "common/util/status.h"
#include "proto/tensorboard.pb.h"

namespace rgmt::metrics_log {

// The file_version of the first record of every event file.
inline constexpr char kEventFileVersion[] = "brain.Event:2";

// Returns seconds since the Unix epoch (microsecond resolution). Thread-safe.
double UnixTimeNow();

// One event file, appended record by record. Not thread-safe: use it from one thread (or
// under the caller's lock). After a failed write every later call returns that error.
class EventFileWriter {
 public:
  // Creates `run_dir` if missing and a new file `events.out.tfevents.<unix-time>.<hostname>
  // .<pid>` in it (".1", ".2", ... appended if that name is taken), then writes the
  // file_version record and flushes. Errors: kInternal naming the path.
  static StatusOr<std::unique_ptr<EventFileWriter>> Create(const std::string& run_dir);

  // Closes the file without fsync, ignoring errors (call Close to see them).
  ~EventFileWriter();
  EventFileWriter(const EventFileWriter&) = delete;
  EventFileWriter& operator=(const EventFileWriter&) = delete;

  // The file's path.
  const std::string& path() const { return path_; }

  // Buffers one event holding the scalar `tag` = `value` at `step`. Errors: kInternal.
  Status WriteScalar(std::string_view tag, int64_t step, float value, double wall_time);

  // Buffers `event` as one record. Errors: kInternal naming the path.
  Status WriteEvent(const tensorboard::Event& event);

  // Hands the buffered records to the OS (visible to readers, survives a process crash).
  Status Flush();

  // Flushes, fsyncs if `sync` (survives a machine crash) and closes; later writes fail with
  // kFailedPrecondition. Closing twice is ok.
  Status Close(bool sync = false);

 private:
  EventFileWriter(std::string path, std::FILE* file) : path_(std::move(path)), file_(file) {}
  Status Fail(const std::string& what);

  std::string path_;
  std::FILE* file_;     // null once closed
  Status error_;        // first write error, returned by every later call
  std::string record_;  // reused framing buffer
};

}  // namespace rgmt::metrics_log

#endif  // RGMT_COMMON_METRICS_LOG_EVENT_WRITER_H_
