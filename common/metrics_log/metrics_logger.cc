#include "common/metrics_log/metrics_logger.h"

namespace rgmt::metrics_log {

Status MetricsLoggerOptions::Validate() const {
  if ((tensorboard || csv) && run_dir.empty()) {
    return InvalidArgumentError("metrics_log: run_dir (\"\") must be set when a writer is on");
  }
  return OkStatus();
}

StatusOr<std::unique_ptr<MetricsLogger>> MetricsLogger::Create(
    const MetricsLoggerOptions& options) {
  RGMT_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<MetricsLogger> logger(new MetricsLogger(options));
  if (options.tensorboard) {
    RGMT_ASSIGN_OR_RETURN(logger->events_, EventFileWriter::Create(options.run_dir));
  }
  if (options.csv) {
    RGMT_ASSIGN_OR_RETURN(logger->csv_, CsvLogger::Open(options.run_dir));
  }
  return logger;
}

void MetricsLogger::Log(std::string_view tag, double value) {
  std::lock_guard<std::mutex> lock(mu_);
  std::string key(tag);
  const auto [it, inserted] = pending_index_.try_emplace(key, pending_.size());
  if (inserted) {
    pending_.emplace_back(std::move(key), value);
  } else {
    pending_[it->second].second = value;
  }
}

Status MetricsLogger::Commit(int64_t step) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::pair<std::string, double>> values;
  values.swap(pending_);
  pending_index_.clear();
  if (closed_) return FailedPreconditionError("metrics_log: Commit after Close");
  if (values.empty()) return OkStatus();
  const double wall_time = UnixTimeNow();
  Status first;
  if (events_ != nullptr) {
    for (const auto& [tag, value] : values) {
      first = events_->WriteScalar(tag, step, static_cast<float>(value), wall_time);
      if (!first.ok()) break;
    }
    if (first.ok()) first = events_->Flush();
  }
  if (csv_ != nullptr) {
    const Status status = csv_->WriteRow(step, wall_time, values);
    if (first.ok()) first = status;
  }
  return first;
}

size_t MetricsLogger::NumPending() const {
  std::lock_guard<std::mutex> lock(mu_);
  return pending_.size();
}

std::string MetricsLogger::event_file_path() const {
  std::lock_guard<std::mutex> lock(mu_);
  return events_ != nullptr ? events_->path() : "";
}

std::string MetricsLogger::csv_path() const {
  std::lock_guard<std::mutex> lock(mu_);
  return csv_ != nullptr ? csv_->path() : "";
}

Status MetricsLogger::Close() {
  std::lock_guard<std::mutex> lock(mu_);
  closed_ = true;
  pending_.clear();
  pending_index_.clear();
  Status first;
  if (events_ != nullptr) first = events_->Close(options_.sync_on_close);
  if (csv_ != nullptr) {
    const Status status = csv_->Close();
    if (first.ok()) first = status;
  }
  return first;
}

}  // namespace rgmt::metrics_log
