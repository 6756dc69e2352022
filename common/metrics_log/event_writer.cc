#include "common/metrics_log/event_writer.h"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <utility>

#include "common/metrics_log/tfrecord.h"
#include "common/util/files.h"

namespace rgmt::metrics_log {
namespace {

std::string HostName() {
  char name[256] = {};
  if (::gethostname(name, sizeof(name) - 1) != 0 || name[0] == '\0') return "localhost";
  return name;
}

}  // namespace

double UnixTimeNow() {
  const auto since_epoch = std::chrono::system_clock::now().time_since_epoch();
  return static_cast<double>(
             std::chrono::duration_cast<std::chrono::microseconds>(since_epoch).count()) *
         1e-6;
}

StatusOr<std::unique_ptr<EventFileWriter>> EventFileWriter::Create(const std::string& run_dir) {
  RGMT_RETURN_IF_ERROR(MakeDirs(run_dir));
  const double now = UnixTimeNow();
  const std::string base = run_dir + "/events.out.tfevents." +
                           std::to_string(static_cast<int64_t>(now)) + "." + HostName() + "." +
                           std::to_string(::getpid());
  std::string path = base;
  std::FILE* file = nullptr;
  for (int suffix = 1;; ++suffix) {
    file = std::fopen(path.c_str(), "wbx");  // "x": fail rather than clobber
    if (file != nullptr) break;
    if (errno != EEXIST || suffix > 1000) {
      return InternalError(path + ": cannot create event file: " + std::strerror(errno));
    }
    path = base + "." + std::to_string(suffix);
  }
  std::unique_ptr<EventFileWriter> writer(new EventFileWriter(std::move(path), file));
  tensorboard::Event header;
  header.set_wall_time(now);
  header.set_file_version(kEventFileVersion);
  RGMT_RETURN_IF_ERROR(writer->WriteEvent(header));
  RGMT_RETURN_IF_ERROR(writer->Flush());
  return writer;
}

EventFileWriter::~EventFileWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

Status EventFileWriter::Fail(const std::string& what) {
  error_ = InternalError(path_ + ": " + what + ": " + std::strerror(errno));
  return error_;
}

Status EventFileWriter::WriteScalar(std::string_view tag, int64_t step, float value,
                                    double wall_time) {
  tensorboard::Event event;
  event.set_wall_time(wall_time);
  event.set_step(step);
  tensorboard::Summary::Value* v = event.mutable_summary()->add_value();
  v->set_tag(std::string(tag));
  v->set_simple_value(value);
  return WriteEvent(event);
}

Status EventFileWriter::WriteEvent(const tensorboard::Event& event) {
  RGMT_RETURN_IF_ERROR(error_);
  if (file_ == nullptr) return FailedPreconditionError(path_ + ": write after Close");
  std::string data;
  if (!event.SerializeToString(&data)) return InternalError(path_ + ": cannot serialize event");
  record_.clear();
  AppendRecord(data, &record_);
  if (std::fwrite(record_.data(), 1, record_.size(), file_) != record_.size()) {
    return Fail("write failed");
  }
  return OkStatus();
}

Status EventFileWriter::Flush() {
  RGMT_RETURN_IF_ERROR(error_);
  if (file_ == nullptr) return FailedPreconditionError(path_ + ": flush after Close");
  if (std::fflush(file_) != 0) return Fail("flush failed");
  return OkStatus();
}

Status EventFileWriter::Close(bool sync) {
  if (file_ == nullptr) return error_;
  Status status = error_.ok() ? Flush() : error_;
  if (status.ok() && sync && ::fsync(::fileno(file_)) != 0) status = Fail("fsync failed");
  if (std::fclose(file_) != 0 && status.ok()) status = Fail("close failed");
  file_ = nullptr;
  return status;
}

}  // namespace rgmt::metrics_log
