// Motion import speed in input frames per second, on the largest shared CSV
// (../shared/motions/g1; lafan1/ at 30 Hz, srb/ at 50 Hz) or, without it, on a generated
// 10000-frame motion (the shipped walk_in_place repeated). Stages are timed separately;
// each figure is the median of --reps runs (default 7).
//   build/bench/motion_import_bench [--reps N] [--csv FILE --fps X]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "common/motion/csv_reader.h"
#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/util/files.h"
#include "common/util/flags.h"
#include "tests/testing/testing.h"

namespace rgmt::motion {
namespace {

namespace fs = std::filesystem;

double MedianSeconds(int reps, const std::function<void()>& fn) {
  std::vector<double> s;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(s.begin(), s.end());
  return s[s.size() / 2];
}

// The largest CSV of the shared folder and its rate, or "" when the folder is absent.
std::pair<std::string, double> LargestSharedCsv() {
  const std::string shared = rgmt::testing::SharedMotionsDir();
  std::pair<std::string, double> best{"", 0};
  uintmax_t best_size = 0;
  if (shared.empty()) return best;
  for (const auto& [folder, fps] : {std::pair<const char*, double>{"lafan1", 30}, {"srb", 50}}) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(shared + "/" + folder, ec)) {
      if (e.path().extension() != ".csv" || e.file_size() <= best_size) continue;
      best_size = e.file_size();
      best = {e.path().string(), fps};
    }
  }
  return best;
}

int Main(int argc, char** argv) {
  int64_t reps = 7;
  std::string csv_path;
  double fps = 0;
  FlagParser flags("motion_import_bench [--reps N] [--csv FILE --fps X]",
                   "Times motion import stages in input frames per second.");
  flags.AddInt("reps", &reps, "timed runs per stage (median reported)");
  flags.AddString("csv", &csv_path, "CSV to import; default the largest shared one");
  flags.AddDouble("fps", &fps, "frame rate of --csv (Hz)");
  if (Status s = flags.Parse({argv + 1, argv + argc}); !s.ok()) {
    std::fprintf(stderr, "motion_import_bench: %s\n", s.message().c_str());
    return 2;
  }
  if (flags.help_requested()) {
    std::printf("%s", flags.Help().c_str());
    return 0;
  }
  rgmt::testing::TempDir tmp;
  if (csv_path.empty()) std::tie(csv_path, fps) = LargestSharedCsv();
  if (csv_path.empty()) {
    // no shared data: the shipped walk_in_place repeated to 10000 frames at 50 Hz
    StatusOr<CsvMotion> walk = ReadMotionCsv(AssetPath("motions/walk_in_place.csv"));
    if (!walk.ok()) {
      std::fprintf(stderr, "motion_import_bench: %s\n", walk.status().message().c_str());
      return 1;
    }
    CsvMotion big;
    while (big.num_frames < 10000) {
      big.values.insert(big.values.end(), walk->values.begin(), walk->values.end());
      big.num_frames += walk->num_frames;
    }
    csv_path = tmp.File("generated_long.csv");
    rgmt::testing::WriteText(csv_path, FormatMotionCsv(big));
    fps = 50;
  }
  StatusOr<std::unique_ptr<Importer>> importer = Importer::Create();
  if (!importer.ok()) {
    std::fprintf(stderr, "motion_import_bench: %s\n", importer.status().message().c_str());
    return 1;
  }
  ImportOptions options = ImportOptions::FromConfig(config::MotionConfig(), fps, "bench");
  const std::string text = *ReadFile(csv_path);
  const CsvMotion csv = *ParseMotionCsv(text, csv_path);
  const int n = csv.num_frames;
  const std::vector<double> qpos_in = CsvToQpos(csv);
  const std::vector<double> qpos = ResampleQpos(qpos_in, fps, options.fps);
  const int m = static_cast<int>(qpos.size() / sim::kNq);
  Motion motion;

  const double t_read = MedianSeconds(reps, [&] { (void)ReadFile(csv_path); });
  const double t_parse = MedianSeconds(reps, [&] { (void)ParseMotionCsv(text, csv_path); });
  const double t_validate =
      MedianSeconds(reps, [&] { (void)(*importer)->ValidateCsv(csv, options, csv_path); });
  const double t_resample =
      MedianSeconds(reps, [&] { (void)ResampleQpos(CsvToQpos(csv), fps, options.fps); });
  const double t_kin =
      MedianSeconds(reps, [&] { motion = (*importer)->FromQpos(qpos, "x", options); });
  const double t_all =
      MedianSeconds(reps, [&] { (void)(*importer)->ImportCsvFile(csv_path, options); });
  MotionLibrary lib = NewLibrary(options.max_clip_s);
  *lib.add_motions() = motion;
  const std::string lib_path = tmp.File("bench.motionlib");
  const double t_write = MedianSeconds(reps, [&] { (void)WriteLibrary(lib_path, lib); });
  const double t_libread = MedianSeconds(reps, [&] { (void)ReadLibrary(lib_path); });

  std::printf(
      "motion_import_bench: %s\n  %d frames at %g Hz -> %d frames at %g Hz, median of %lld runs\n",
      csv_path.c_str(), n, fps, m, options.fps, static_cast<long long>(reps));
  auto row = [&](const char* stage, double s) {
    std::printf("  %-44s %9.2f ms  %12.0f input frames/s\n", stage, 1e3 * s, n / s);
  };
  row("read file", t_read);
  row("parse CSV", t_parse);
  row("validate (quaternion, joint ranges)", t_validate);
  row("reorder + resample", t_resample);
  row("velocities + FK + body velocities + clips", t_kin);
  row("whole import (ImportCsvFile)", t_all);
  row("write library (serialize, crc, fsync)", t_write);
  row("read library (read, crc, parse, validate)", t_libread);
  std::printf("  library file: %.1f MB for %d frames (%.0f bytes/frame)\n",
              fs::file_size(lib_path) / 1e6, m, static_cast<double>(fs::file_size(lib_path)) / m);
  return 0;
}

}  // namespace
}  // namespace rgmt::motion

int main(int argc, char** argv) { return rgmt::motion::Main(argc, argv); }
