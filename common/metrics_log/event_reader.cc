#include "common/metrics_log/event_reader.h"

#include <algorithm>
#include <filesystem>
#include <string_view>
#include <system_error>

#include "common/metrics_log/tfrecord.h"
#include "common/util/files.h"
#include "proto/tensorboard.pb.h"

namespace rgmt::metrics_log {

StatusOr<EventFileContents> ReadEventFile(const std::string& path,
                                          const ReadEventFileOptions& options) {
  RGMT_ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  EventFileContents contents;
  size_t offset = 0;
  std::string_view data;
  std::string error;
  tensorboard::Event event;
  for (;;) {
    const size_t record_offset = offset;
    const RecordStatus status = ReadRecord(bytes, &offset, &data, &error);
    if (status == RecordStatus::kEnd) break;
    if (status == RecordStatus::kCorrupt) return DataLossError(path + ": " + error);
    if (status == RecordStatus::kTruncated) {
      Status truncation = DataLossError(path + ": " + error);
      if (!options.allow_truncated_tail) return truncation;
      contents.truncation = std::move(truncation);
      break;
    }
    if (!event.ParseFromArray(data.data(), static_cast<int>(data.size()))) {
      return DataLossError(path + ": byte offset " + std::to_string(record_offset) +
                           ": record is not a tensorboard Event");
    }
    ++contents.num_events;
    if (event.has_file_version() && contents.file_version.empty()) {
      contents.file_version = event.file_version();
    }
    if (!event.has_summary()) continue;
    for (const tensorboard::Summary::Value& value : event.summary().value()) {
      if (!value.has_simple_value()) continue;
      contents.scalars.push_back(
          ScalarEvent{value.tag(), event.step(), value.simple_value(), event.wall_time()});
    }
  }
  return contents;
}

StatusOr<std::vector<std::string>> ListEventFiles(const std::string& run_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(run_dir, ec)) return NotFoundError(run_dir + ": no such folder");
  std::vector<std::string> paths;
  for (fs::directory_iterator it(run_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.find("tfevents") != std::string::npos && it->is_regular_file(ec)) {
      paths.push_back(it->path().string());
    }
  }
  if (ec) return InternalError(run_dir + ": cannot list folder: " + ec.message());
  std::sort(paths.begin(), paths.end());
  return paths;
}

}  // namespace rgmt::metrics_log
