// `rgmt motion import|inspect|generate` (usage in deploy/cli/motion_command.h).
#include "deploy/cli/motion_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "common/config/config.h"
#include "common/motion/import.h"
#include "common/motion/library.h"
#include "common/motion/synthetic.h"
#include "common/sim/model.h"
#include "common/util/flags.h"

namespace rgmt::deploy {
namespace {

using motion::ClipStats;
using motion::MotionLibrary;

// Prints "rgmt motion SUB: message" and returns the exit code for `status`.
int Fail(const char* sub, const Status& status) {
  std::cerr << "rgmt motion " << sub << ": " << status.message() << "\n";
  return ExitCodeFor(status);
}

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

double Median(std::vector<double> v) { return motion::Percentile(std::move(v), 50); }

// The motion figures of a run config: defaults, then --config FILE, then each --set.
StatusOr<config::MotionConfig> LoadMotionConfig(const std::string& path,
                                                const std::vector<std::string>& sets) {
  RGMT_ASSIGN_OR_RETURN(const config::RunConfig run, config::LoadRunConfig(path, sets));
  return run.motions();
}

void AddConfigFlags(FlagParser* flags, std::string* config_path, std::vector<std::string>* sets) {
  flags->AddString("config", config_path,
                   "run config (text format) for the motions.* figures; empty = defaults");
  flags->AddRepeated("set", sets, "override a config field, e.g. --set motions.max_clip_s=5");
}

// The library an import adds to: LIB's motions with --append (when LIB exists; its clips must
// be cut at the same max_clip_s), else a new one.
StatusOr<MotionLibrary> StartLibrary(const std::string& out, bool append, double max_clip_s) {
  if (!append || !std::filesystem::exists(out)) return motion::NewLibrary(max_clip_s);
  RGMT_ASSIGN_OR_RETURN(MotionLibrary existing, motion::ReadLibrary(out));
  if (existing.max_clip_s() != max_clip_s) {
    return InvalidArgumentError(out + ": its clips are cut at " + Fmt("%g", existing.max_clip_s()) +
                                " s, this import uses max_clip_s " + Fmt("%g", max_clip_s));
  }
  return existing;
}

// Imports one CSV into `library`, prints a line about it, and returns its input frames.
StatusOr<int64_t> ImportOne(const std::string& file, const motion::ImportOptions& options,
                            motion::Importer* importer, MotionLibrary* library) {
  RGMT_ASSIGN_OR_RETURN(motion::Motion m, importer->ImportCsvFile(file, options));
  const int64_t frames = m.source_frames();
  std::cout << file << ": " << m.name() << ", " << frames << " frames at "
            << Fmt("%g", options.source_fps) << " Hz -> " << m.num_frames() << " at "
            << Fmt("%g", m.fps()) << " Hz (" << Fmt("%.2f", m.num_frames() / m.fps()) << " s), "
            << m.clips_size() << (m.clips_size() == 1 ? " clip" : " clips") << "\n";
  RGMT_RETURN_IF_ERROR(motion::AddMotion(std::move(m), library).WithPrefix(file));
  return frames;
}

int Import(const std::vector<std::string>& args) {
  std::vector<std::string> inputs;
  std::string out;
  double fps = 50.0;
  std::string source = "unknown";
  bool append = false;
  std::string config_path;
  std::vector<std::string> sets;
  FlagParser flags(
      "rgmt motion import CSV|DIR... -o LIB [--fps X] [--source TAG] [--append]",
      "Imports G1 motion CSVs (36 columns: root x y z, root quat x y z w, 29 joint angles;\n"
      "no header) into a motion library: resampled to motions.fps (50 Hz), velocities by\n"
      "finite differences, tracked-body kinematics, clips of <= motions.max_clip_s (10 s).\n"
      "All inputs share --fps. A folder imports every .csv in it. Bad input is refused\n"
      "(exit 2) naming the file, line and column, and LIB is left as it was.");
  flags.SetPositionals("CSV|DIR", &inputs, "motion CSV files or folders of them", 1);
  flags.AddString("o", &out, "output motion library file (written atomically)", true);
  flags.AddDouble("fps", &fps, "frame rate of the input files (Hz)");
  flags.AddString("source", &source, "source tag stored with each motion (lafan1, amass, ...)");
  flags.AddBool("append", &append, "add to LIB's motions instead of replacing LIB");
  AddConfigFlags(&flags, &config_path, &sets);
  if (Status s = flags.Parse(args); !s.ok()) return Fail("import", s);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return kExitOk;
  }
  if (!(fps > 0))
    return Fail("import", InvalidArgumentError("--fps (" + Fmt("%g", fps) + ") must be > 0"));
  if (source.empty()) return Fail("import", InvalidArgumentError("--source must not be empty"));
  StatusOr<config::MotionConfig> cfg = LoadMotionConfig(config_path, sets);
  if (!cfg.ok()) return Fail("import", cfg.status());
  const motion::ImportOptions options = motion::ImportOptions::FromConfig(*cfg, fps, source);
  if (Status s = options.Validate(); !s.ok()) return Fail("import", s);
  StatusOr<std::vector<std::string>> files = ExpandCsvInputs(inputs);
  if (!files.ok()) return Fail("import", files.status());

  StatusOr<MotionLibrary> library = StartLibrary(out, append, options.max_clip_s);
  if (!library.ok()) return Fail("import", library.status());
  StatusOr<std::unique_ptr<motion::Importer>> importer = motion::Importer::Create();
  if (!importer.ok()) {
    std::cerr << "rgmt motion import: " << importer.status().message() << "\n";
    return kExitFailure;
  }
  const auto start = std::chrono::steady_clock::now();
  int64_t input_frames = 0;
  for (const std::string& file : *files) {
    StatusOr<int64_t> frames = ImportOne(file, options, importer->get(), &*library);
    if (!frames.ok()) return Fail("import", frames.status());
    input_frames += *frames;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (Status s = motion::WriteLibrary(out, *library); !s.ok()) {
    std::cerr << "rgmt motion import: " << s.message() << "\n";
    return kExitFailure;
  }
  std::cout << "wrote " << out << ": " << library->motions_size() << " motions, "
            << motion::AllClips(*library).size() << " clips; imported " << input_frames
            << " input frames in " << Fmt("%.3f", seconds) << " s ("
            << Fmt("%.0f", input_frames / std::max(seconds, 1e-9)) << " frames/s)\n";
  return kExitOk;
}

int Inspect(const std::vector<std::string>& args) {
  std::vector<std::string> positionals;
  std::string format_text = "table";
  std::string config_path;
  std::vector<std::string> sets;
  FlagParser flags("rgmt motion inspect LIB [--format table|csv|json]",
                   "Lists a motion library's clips with their kinematic statistics: frames,\n"
                   "duration, peak and 99th-percentile root linear / angular and joint speeds,\n"
                   "airborne ratio (both feet above ground + motions.airborne_height_m), and per\n"
                   "source the median of the clips' 99th-percentile figures.");
  flags.SetPositionals("LIB", &positionals, "motion library file", 1);
  flags.AddString("format", &format_text, "table, csv or json");
  AddConfigFlags(&flags, &config_path, &sets);
  if (Status s = flags.Parse(args); !s.ok()) return Fail("inspect", s);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return kExitOk;
  }
  if (positionals.size() != 1) {
    return Fail("inspect", InvalidArgumentError("expected one LIB argument, got " +
                                                std::to_string(positionals.size())));
  }
  StatusOr<StatsFormat> format = ParseStatsFormat(format_text);
  if (!format.ok()) return Fail("inspect", format.status());
  StatusOr<config::MotionConfig> cfg = LoadMotionConfig(config_path, sets);
  if (!cfg.ok()) return Fail("inspect", cfg.status());
  StatusOr<MotionLibrary> library = motion::ReadLibrary(positionals[0]);
  if (!library.ok()) return Fail("inspect", library.status());
  const std::vector<ClipStats> stats =
      motion::ComputeLibraryStats(*library, cfg->airborne_height_m());
  std::cout << FormatLibraryReport(*library, positionals[0], stats, *format);
  return kExitOk;
}

int Generate(const std::vector<std::string>& args) {
  std::string dir;
  FlagParser flags("rgmt motion generate -o DIR",
                   "Writes the shipped synthetic motions (stand, squat, walk_in_place, arm_swing,\n"
                   "small_jump; 50 Hz G1 CSVs) into DIR. The committed copies live in\n"
                   "common/assets/motions/.");
  flags.AddString("o", &dir, "output folder (created if missing)", true);
  if (Status s = flags.Parse(args); !s.ok()) return Fail("generate", s);
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return kExitOk;
  }
  StatusOr<sim::ModelPtr> model = sim::LoadG1Model();
  if (!model.ok()) {
    std::cerr << "rgmt motion generate: " << model.status().message() << "\n";
    return kExitFailure;
  }
  StatusOr<std::vector<motion::SyntheticMotion>> motions =
      motion::GenerateShippedMotions(model->get());
  StatusOr<std::vector<std::string>> paths =
      motions.ok() ? motion::WriteSyntheticMotions(*motions, dir)
                   : StatusOr<std::vector<std::string>>(motions.status());
  if (!paths.ok()) {
    std::cerr << "rgmt motion generate: " << paths.status().message() << "\n";
    return kExitFailure;
  }
  for (size_t i = 0; i < paths->size(); ++i) {
    std::cout << (*paths)[i] << ": " << (*motions)[i].frames.num_frames << " frames at "
              << Fmt("%g", motion::kSyntheticFps) << " Hz\n";
  }
  return kExitOk;
}

void PrintHelp(std::ostream& out) {
  out << "usage: rgmt motion SUBCOMMAND [FLAGS...]\n\n"
         "G1 reference motions: CSV import, library inspection, shipped motion generation.\n\n"
         "subcommands:\n"
         "  import    import motion CSVs into a motion library file\n"
         "  inspect   list a library's clips and their kinematic statistics\n"
         "  generate  write the shipped synthetic motion CSVs\n\n"
         "`rgmt motion SUBCOMMAND --help` describes its flags. Exit codes: 0 ok, 1 runtime\n"
         "failure, 2 bad input.\n";
}

// --- report formatting ---

struct Column {
  const char* name;
  const char* format;
  double ClipStats::*field;
};

const Column kStatColumns[] = {
    {"root_v_peak", "%.3f", &ClipStats::root_lin_speed_peak},
    {"root_v_p99", "%.3f", &ClipStats::root_lin_speed_p99},
    {"root_w_peak", "%.3f", &ClipStats::root_ang_speed_peak},
    {"root_w_p99", "%.3f", &ClipStats::root_ang_speed_p99},
    {"joint_v_peak", "%.3f", &ClipStats::joint_speed_peak},
    {"joint_v_p99", "%.3f", &ClipStats::joint_speed_p99},
    {"airborne", "%.3f", &ClipStats::airborne_ratio},
};

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += Fmt("\\u%04x", static_cast<unsigned char>(c));
    } else {
      out.push_back(c);
    }
  }
  return out + "\"";
}

std::string Pad(std::string s, size_t width, bool right) {
  if (s.size() >= width) return s;
  return right ? std::string(width - s.size(), ' ') + s : s + std::string(width - s.size(), ' ');
}

// Per source: clips, hours, median of p99 root v / root w / joint v and of airborne ratio.
struct SourceSummary {
  int clips = 0;
  double seconds = 0;
  std::vector<double> root_v, root_w, joint_v, airborne;
};

std::map<std::string, SourceSummary> Summarize(const std::vector<ClipStats>& stats) {
  std::map<std::string, SourceSummary> out;
  for (const ClipStats& s : stats) {
    SourceSummary& sum = out[s.source];
    ++sum.clips;
    sum.seconds += s.duration_s;
    sum.root_v.push_back(s.root_lin_speed_p99);
    sum.root_w.push_back(s.root_ang_speed_p99);
    sum.joint_v.push_back(s.joint_speed_p99);
    sum.airborne.push_back(s.airborne_ratio);
  }
  return out;
}

std::string TableReport(const MotionLibrary& library, const std::string& filename,
                        const std::vector<ClipStats>& stats) {
  std::ostringstream out;
  double seconds = 0;
  for (const ClipStats& s : stats) seconds += s.duration_s;
  out << filename << ": " << library.motions_size() << " motions, " << stats.size() << " clips, "
      << Fmt("%.1f", seconds) << " s (schema " << library.schema_version()
      << ", clips <= " << Fmt("%g", library.max_clip_s()) << " s)\n";
  size_t name_w = 6;
  size_t source_w = 6;
  for (const ClipStats& s : stats) {
    name_w = std::max(name_w, s.motion.size());
    source_w = std::max(source_w, s.source.size());
  }
  out << Pad("motion", name_w, false) << "  clip  " << Pad("source", source_w, false)
      << "  start  frames   dur_s";
  for (const Column& c : kStatColumns) out << "  " << Pad(c.name, 12, true);
  out << "\n";
  for (const ClipStats& s : stats) {
    out << Pad(s.motion, name_w, false) << "  " << Pad(std::to_string(s.clip), 4, true) << "  "
        << Pad(s.source, source_w, false) << "  " << Pad(std::to_string(s.start_frame), 5, true)
        << "  " << Pad(std::to_string(s.num_frames), 6, true) << "  "
        << Pad(Fmt("%.2f", s.duration_s), 6, true);
    for (const Column& c : kStatColumns) out << "  " << Pad(Fmt(c.format, s.*c.field), 12, true);
    out << "\n";
  }
  out << "\nper source, median over clips of the 99th-percentile figures:\n"
      << Pad("source", source_w, false) << "  clips    hours  root_v_p99  root_w_p99  joint_v_p99"
      << "  airborne\n";
  for (const auto& [source, sum] : Summarize(stats)) {
    out << Pad(source, source_w, false) << "  " << Pad(std::to_string(sum.clips), 5, true) << "  "
        << Pad(Fmt("%.3f", sum.seconds / 3600), 7, true) << "  "
        << Pad(Fmt("%.3f", Median(sum.root_v)), 10, true) << "  "
        << Pad(Fmt("%.3f", Median(sum.root_w)), 10, true) << "  "
        << Pad(Fmt("%.3f", Median(sum.joint_v)), 11, true) << "  "
        << Pad(Fmt("%.3f", Median(sum.airborne)), 8, true) << "\n";
  }
  return out.str();
}

std::string CsvReport(const std::vector<ClipStats>& stats) {
  std::ostringstream out;
  out << "motion,clip,source,start_frame,num_frames,duration_s";
  for (const Column& c : kStatColumns) out << "," << c.name;
  out << "\n";
  for (const ClipStats& s : stats) {
    out << s.motion << "," << s.clip << "," << s.source << "," << s.start_frame << ","
        << s.num_frames << "," << Fmt("%.4f", s.duration_s);
    for (const Column& c : kStatColumns) out << "," << Fmt("%.6g", s.*c.field);
    out << "\n";
  }
  return out.str();
}

std::string JsonReport(const MotionLibrary& library, const std::string& filename,
                       const std::vector<ClipStats>& stats) {
  std::ostringstream out;
  out << "{\"library\": " << JsonString(filename)
      << ", \"schema_version\": " << library.schema_version()
      << ", \"max_clip_s\": " << Fmt("%g", library.max_clip_s())
      << ", \"motions\": " << library.motions_size() << ",\n \"clips\": [";
  for (size_t i = 0; i < stats.size(); ++i) {
    const ClipStats& s = stats[i];
    out << (i ? ",\n  " : "\n  ") << "{\"motion\": " << JsonString(s.motion)
        << ", \"clip\": " << s.clip << ", \"source\": " << JsonString(s.source)
        << ", \"start_frame\": " << s.start_frame << ", \"num_frames\": " << s.num_frames
        << ", \"duration_s\": " << Fmt("%.4f", s.duration_s);
    for (const Column& c : kStatColumns)
      out << ", \"" << c.name << "\": " << Fmt("%.6g", s.*c.field);
    out << "}";
  }
  out << "]}\n";
  return out.str();
}

}  // namespace

StatusOr<StatsFormat> ParseStatsFormat(const std::string& text) {
  if (text == "table") return StatsFormat::kTable;
  if (text == "csv") return StatsFormat::kCsv;
  if (text == "json") return StatsFormat::kJson;
  return InvalidArgumentError("--format (" + text + ") must be table, csv or json");
}

StatusOr<std::vector<std::string>> ExpandCsvInputs(const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    std::error_code ec;
    const fs::file_status st = fs::status(input, ec);
    if (!fs::exists(st)) return NotFoundError(input + ": no such file or folder");
    if (fs::is_directory(st)) {
      std::vector<std::string> found;
      for (const fs::directory_entry& e : fs::directory_iterator(input, ec)) {
        if (e.is_regular_file() && e.path().extension() == ".csv")
          found.push_back(e.path().string());
      }
      if (found.empty()) return InvalidArgumentError(input + ": folder holds no .csv files");
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(st)) {
      files.push_back(input);
    } else {
      return InvalidArgumentError(input + ": not a regular file");
    }
  }
  return files;
}

std::string FormatLibraryReport(const MotionLibrary& library, const std::string& filename,
                                const std::vector<ClipStats>& stats, StatsFormat format) {
  switch (format) {
    case StatsFormat::kCsv:
      return CsvReport(stats);
    case StatsFormat::kJson:
      return JsonReport(library, filename, stats);
    case StatsFormat::kTable:
      break;
  }
  return TableReport(library, filename, stats);
}

int MotionMain(const std::vector<std::string>& args) {
  if (args.empty()) {
    PrintHelp(std::cerr);
    return kExitBadInput;
  }
  const std::string& sub = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (sub == "--help" || sub == "-h" || sub == "help") {
    PrintHelp(std::cout);
    return kExitOk;
  }
  if (sub == "import") return Import(rest);
  if (sub == "inspect") return Inspect(rest);
  if (sub == "generate") return Generate(rest);
  std::cerr << "rgmt motion: unknown subcommand '" << sub << "' (see rgmt motion --help)\n";
  return kExitBadInput;
}

}  // namespace rgmt::deploy
