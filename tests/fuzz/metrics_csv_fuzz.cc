// RUN/metrics.csv as found on disk (a torn row, a foreign file, any bytes): the input is the
// file. `rgmt report` and `rgmt eval` read it with ReadMetricsColumn, a resumed learner with
// CsvLogger::Open. Properties: each refuses with a message or reads; a column read has one
// value per step; a resumed logger appends a row that reads back (its step and value) after
// the rows the file held.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/metrics_log/csv_logger.h"
#include "common/util/files.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

namespace {

const std::string& Dir() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/rgmt-fuzz-metrics.XXXXXX";
    fuzz::Require(::mkdtemp(tmpl) != nullptr, "a temp dir");
    return std::string(tmpl);
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& dir = Dir();
  const std::string path = dir + "/" + metrics_log::kCsvFileName;
  fuzz::Require(WriteFileAtomic(path, std::string(fuzz::Bytes(data, size))).ok(),
                "the input written");
  size_t rows_before = 0;
  for (const char* tag : {"step", "wall_time", "loss/total", ""}) {
    const StatusOr<metrics_log::MetricsColumn> col = metrics_log::ReadMetricsColumn(dir, tag);
    if (!col.ok()) {
      fuzz::Require(!col.status().message().empty(), "a refused metrics.csv says why");
      continue;
    }
    fuzz::Require(col->steps.size() == col->values.size(), "one value per step");
    if (std::string(tag) == "step") rows_before = col->steps.size();
  }
  StatusOr<std::unique_ptr<metrics_log::CsvLogger>> log = metrics_log::CsvLogger::Open(dir);
  if (!log.ok()) {
    fuzz::Require(!log.status().message().empty(), "a refused resume says why");
    return 0;
  }
  std::vector<std::pair<std::string, double>> row;
  for (const std::string& t : (*log)->tags()) row.emplace_back(t, 0.5);
  if (row.empty()) row.emplace_back("loss/total", 0.5);
  const Status w = (*log)->WriteRow(123456789, 1.0, row);
  fuzz::Require((*log)->Close().ok(), "the logger closes");
  if (!w.ok()) {
    fuzz::Require(!w.message().empty(), "a refused row says why");
    return 0;
  }
  const StatusOr<metrics_log::MetricsColumn> col =
      metrics_log::ReadMetricsColumn(dir, row.front().first);
  fuzz::Require(col.ok(), "the resumed file reads");
  fuzz::Require(!col->steps.empty() && col->steps.back() == 123456789 && col->values.back() == 0.5,
                "the appended row reads back last");
  fuzz::Require(col->steps.size() >= 1 && col->steps.size() <= rows_before + 1,
                "the append adds one row at most to what was read");
  return 0;
}
