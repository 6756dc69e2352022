#include "common/metrics_log/csv_logger.h"

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <unordered_set>

#include "common/util/files.h"
#include "common/util/log.h"

namespace rgmt::metrics_log {
namespace {

// A line without its CR of a CRLF ending (as Open reads a resumed header).
std::string_view WithoutCr(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

std::vector<std::string> Split(std::string_view line) {
  std::vector<std::string> cells;
  size_t start = 0;
  for (;;) {
    const size_t comma = line.find(',', start);
    cells.emplace_back(line.substr(start, comma - start));
    if (comma == std::string_view::npos) return cells;
    start = comma + 1;
  }
}

std::string Join(const std::vector<std::string>& cells) {
  std::string out;
  for (const std::string& cell : cells) out += (out.empty() ? "" : ",") + cell;
  return out;
}

bool ValidTag(const std::string& tag) {
  return !tag.empty() && tag.find_first_of(",\"\r\n") == std::string::npos;
}

// Cuts `*text` (the bytes of `path`) back to its last newline, on disk too.
Status DropIncompleteLine(const std::string& path, std::string* text) {
  const size_t newline = text->rfind('\n');
  const size_t keep = newline == std::string::npos ? 0 : newline + 1;
  if (keep == text->size()) return OkStatus();
  RGMT_LOG(WARNING) << path << ": dropping an incomplete last line of " << text->size() - keep
                    << " bytes (a crash mid-write?)";
  std::error_code ec;
  std::filesystem::resize_file(path, keep, ec);
  if (ec) return InternalError(path + ": cannot cut the incomplete last line: " + ec.message());
  text->resize(keep);
  return OkStatus();
}

}  // namespace

StatusOr<std::unique_ptr<CsvLogger>> CsvLogger::Open(const std::string& run_dir) {
  RGMT_RETURN_IF_ERROR(MakeDirs(run_dir));
  const std::string path = run_dir + "/" + kCsvFileName;
  StatusOr<std::string> existing = ReadFile(path);
  if (!existing.ok() && existing.status().code() != StatusCode::kNotFound) {
    return existing.status();
  }
  std::string text = existing.ok() ? std::move(existing).value() : std::string();
  RGMT_RETURN_IF_ERROR(DropIncompleteLine(path, &text));
  std::vector<std::string> tags;
  if (!text.empty()) {
    std::string_view header(text.data(), text.find('\n'));
    if (!header.empty() && header.back() == '\r') header.remove_suffix(1);
    tags = Split(header);
    const std::unordered_set<std::string> distinct(tags.begin(), tags.end());
    bool valid = tags.size() > 2 && tags[0] == "step" && tags[1] == "wall_time" &&
                 distinct.size() == tags.size();
    for (size_t i = 2; valid && i < tags.size(); ++i) valid = ValidTag(tags[i]);
    if (!valid) {
      return DataLossError(path + ":1: header \"" + std::string(header) +
                           "\" must be step,wall_time,<distinct tags>");
    }
    tags.erase(tags.begin(), tags.begin() + 2);
  }
  std::FILE* file = std::fopen(path.c_str(), "ab");
  if (file == nullptr) return InternalError(path + ": cannot open: " + std::strerror(errno));
  std::unique_ptr<CsvLogger> logger(new CsvLogger(path, file));
  logger->resumed_ = !tags.empty();
  for (size_t i = 0; i < tags.size(); ++i) logger->index_[tags[i]] = i;
  logger->tags_ = std::move(tags);
  return logger;
}

CsvLogger::~CsvLogger() {
  if (file_ != nullptr) std::fclose(file_);
}

Status CsvLogger::SetColumns(const std::vector<std::pair<std::string, double>>& values) {
  if (!resumed_) {
    tags_.clear();
    index_.clear();
    for (const auto& [tag, value] : values) {
      index_[tag] = tags_.size();
      tags_.push_back(tag);
    }
    return OkStatus();
  }
  bool same = values.size() == tags_.size();
  for (size_t i = 0; same && i < values.size(); ++i) same = index_.count(values[i].first) > 0;
  if (same) return OkStatus();
  std::vector<std::string> logged;
  for (const auto& [tag, value] : values) logged.push_back(tag);
  return FailedPreconditionError(path_ + ": existing header step,wall_time," + Join(tags_) +
                                 " differs from the logged tags " + Join(logged));
}

Status CsvLogger::WriteRow(int64_t step, double wall_time,
                           const std::vector<std::pair<std::string, double>>& values) {
  if (file_ == nullptr) return FailedPreconditionError(path_ + ": write after Close");
  const std::string at = path_ + ": step " + std::to_string(step);
  if (values.empty()) return InvalidArgumentError(at + ": a row needs at least one value");
  std::unordered_set<std::string_view> seen;
  for (const auto& [tag, value] : values) {
    if (!ValidTag(tag)) {
      return InvalidArgumentError(at + ": tag \"" + tag +
                                  "\" must be non-empty without ',', '\"', CR or LF");
    }
    if (!seen.insert(tag).second) {
      return InvalidArgumentError(at + ": tag \"" + tag + "\" appears twice in the row");
    }
  }
  std::string out;
  if (!checked_) {
    RGMT_RETURN_IF_ERROR(SetColumns(values));
    if (!resumed_) out = "step,wall_time," + Join(tags_) + "\n";
  }
  std::vector<const double*> cells(tags_.size(), nullptr);
  for (const auto& [tag, value] : values) {
    const auto it = index_.find(tag);
    if (it == index_.end()) {
      return InvalidArgumentError(at + ": tag \"" + tag +
                                  "\" is not a column (the first row fixed them: " + Join(tags_) +
                                  ")");
    }
    cells[it->second] = &value;
  }
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%" PRId64 ",%.6f", step, wall_time);
  out += buf;
  for (const double* cell : cells) {
    out += ',';
    if (cell == nullptr) continue;
    std::snprintf(buf, sizeof(buf), "%.9g", *cell);
    out += buf;
  }
  out += '\n';
  if (std::fwrite(out.data(), 1, out.size(), file_) != out.size() || std::fflush(file_) != 0) {
    return InternalError(path_ + ": write failed: " + std::strerror(errno));
  }
  checked_ = true;
  return OkStatus();
}

Status CsvLogger::Close() {
  if (file_ == nullptr) return OkStatus();
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0) return InternalError(path_ + ": close failed: " + std::strerror(errno));
  return OkStatus();
}

StatusOr<MetricsColumn> ReadMetricsColumn(const std::string& run_dir, const std::string& tag) {
  const std::string path = run_dir + "/" + kCsvFileName;
  RGMT_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  const std::string_view all(text);
  size_t eol = all.find('\n');
  if (eol == std::string_view::npos) return NotFoundError(path + ": no complete header line");
  // CRLF lines read as LF ones, as CsvLogger::Open reads them (found by the metrics_csv fuzz
  // target: a resumed CRLF header was a column to the logger and none to this reader).
  const std::vector<std::string> header = Split(WithoutCr(all.substr(0, eol)));
  const auto col_it = std::find(header.begin(), header.end(), tag);
  if (header.empty() || header.front() != "step" || col_it == header.end()) {
    return NotFoundError(path + ": no column '" + tag + "'");
  }
  const size_t col = static_cast<size_t>(col_it - header.begin());
  auto number = [](const std::string& cell) {
    char* end = nullptr;
    const double v = std::strtod(cell.c_str(), &end);
    return cell.empty() || *end != '\0' ? std::nan("") : v;
  };
  MetricsColumn out;
  for (size_t b = eol + 1; b < all.size(); b = eol + 1) {
    eol = all.find('\n', b);
    if (eol == std::string_view::npos) break;  // a torn last line
    const std::vector<std::string> cells = Split(WithoutCr(all.substr(b, eol - b)));
    if (cells.size() != header.size()) continue;
    out.steps.push_back(number(cells[0]));
    out.values.push_back(number(cells[col]));
  }
  return out;
}

}  // namespace rgmt::metrics_log
