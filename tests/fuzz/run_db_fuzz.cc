// `rgmt stats` over a damaged run.db: the input is written as a database file and opened
// read-only, as `rgmt stats` and the launcher's progress line do; every query they make
// returns rows or a Status (a corrupt page, a wrong schema, a NULL or wrongly typed cell),
// never a crash, and the rows it returns print in every output format.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/store/format.h"
#include "common/store/run_db.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

namespace {

void Print(const StatusOr<store::Table>& t) {
  if (!t.ok()) return;
  for (store::OutputFormat f :
       {store::OutputFormat::kTable, store::OutputFormat::kCsv, store::OutputFormat::kJson}) {
    (void)store::FormatTable(*t, f);
  }
}

template <typename Rows>
void Count(const StatusOr<Rows>& rows) {
  if (rows.ok()) {
    volatile size_t n = rows->size();
    (void)n;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // On tmpfs when there is one (no fsync, no disk): the file is rewritten for every input.
  static const std::string& dir = *new std::string([] {
    const std::filesystem::path base = std::filesystem::is_directory("/dev/shm")
                                           ? std::filesystem::path("/dev/shm")
                                           : std::filesystem::temp_directory_path();
    std::string d = (base / ("rgmt_fuzz_run_db." + std::to_string(::getpid()))).string();
    std::filesystem::create_directories(d);
    return d;
  }());
  static const int cleanup = std::atexit([] { std::filesystem::remove_all(dir); });
  (void)cleanup;
  const std::string path = dir + "/run.db";
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    fuzz::Require(f != nullptr && std::fwrite(data, 1, size, f) == size && std::fclose(f) == 0,
                  "the input is written");
  }
  StatusOr<std::unique_ptr<store::RunDb>> db = store::RunDb::Open(path, store::Mode::kReadOnly);
  if (!db.ok()) {
    fuzz::Require(!db.status().message().empty(), "a refused database says why");
    return 0;
  }
  store::RunDb& d = **db;
  Count(d.ListRuns());
  Count(d.ListMotions());
  Count(d.ListClips());
  Count(d.ListClips(store::ClipSet::kMastered));
  Count(d.ListBins());
  Count(d.ListBins("acquisition"));
  Count(d.ListActors());
  Count(d.ListIterations());
  (void)d.LastIteration();
  Print(d.Query("SELECT * FROM bins ORDER BY global_bin LIMIT 50"));
  Print(
      d.Query("SELECT iteration, samples_per_s, success_rate FROM iterations ORDER BY iteration "
              "DESC LIMIT 5"));
  return 0;
}
