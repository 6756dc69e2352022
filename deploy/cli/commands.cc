#include "deploy/cli/commands.h"

#include <csignal>
#include <filesystem>
#include <iostream>

#include "common/protocol/process.h"

namespace rgmt::deploy {
namespace {

std::atomic<bool> g_stop{false};
void OnStopSignal(int sig) {
  g_stop.store(true);
  std::signal(sig, SIG_DFL);
}

struct Subcommand {
  const char* name;
  int (*run)(const std::vector<std::string>&);
  const char* help;
};

const Subcommand kSubcommands[] = {
    {"train", TrainMain,
     "train a tracking policy (Stage I, or Stage II with --stage 2 --from CKPT)"},
    {"node", NodeMain, "run one cluster node's share of a run, supervised (rgmt.sbatch's node.sh)"},
    {"stratify", StratifyMain, "split clips into mastered / challenging sets with pi_base"},
    {"eval", EvalMain, "evaluate a checkpoint: success, MPJPE, d_vel, d_acc over seeds"},
    {"export", ExportMain, "write a checkpoint's actor as an ONNX model with its deploy metadata"},
    {"render", RenderMain,
     "render a rollout (or the reference) to a video with MuJoCo offscreen + ffmpeg"},
    {"deploy", DeployMain,
     "run a policy at 50 Hz against a motion or a live mocap stream (MuJoCo as the robot)"},
    {"stream", StreamMain,
     "publish a motion file as a live mocap stream, with capture imperfections"},
    {"report", ReportMain,
     "one HTML page of runs: curves, results table, trade-off, error heatmap"},
    {"stats", StatsMain, "query a run's database (bins, clips, actors, iterations), live-safe"},
    {"motion", MotionMain, "import, inspect and generate G1 reference motions"},
    {"config", ConfigMain, "show the effective run config or check a config file"},
    {"security", SecurityMain,
     "make a run's CA and role certificates for an authenticated, encrypted bus"},
};

void PrintHelp(std::ostream& out) {
  out << "usage: rgmt SUBCOMMAND [FLAGS...]\n\n"
         "rgmt trains a Unitree G1 humanoid to track human motion (Extreme-RGMT).\n\n"
         "subcommands:\n";
  for (const Subcommand& s : kSubcommands) {
    std::string name = s.name;
    name.resize(10, ' ');
    out << "  " << name << s.help << "\n";
  }
  out << "\n`rgmt SUBCOMMAND --help` describes its flags. Exit codes: 0 ok, 1 runtime failure,\n"
         "2 bad input.\n";
}

}  // namespace

std::optional<int> ParseOrExit(FlagParser& flags, const std::vector<std::string>& args,
                               const char* name) {
  if (Status s = flags.Parse(args); !s.ok()) {
    std::cerr << "rgmt " << name << ": " << s.message() << "\n";
    return kExitBadInput;
  }
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return kExitOk;
  }
  return std::nullopt;
}

int ExitCodeFor(const Status& status) { return protocol::ExitCodeFor(status); }

std::string RunConfigBesideCheckpoint(const std::string& checkpoint) {
  const std::filesystem::path dir = std::filesystem::path(checkpoint).parent_path();
  if (dir.filename() != "checkpoints") return "";
  const std::filesystem::path cfg = dir.parent_path() / "config.textproto";
  std::error_code ec;
  return std::filesystem::is_regular_file(cfg, ec) ? cfg.string() : "";
}

const std::atomic<bool>* InstallStopSignals() {
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
  return &g_stop;
}

int RgmtMain(const std::vector<std::string>& args) {
  if (args.empty()) {
    PrintHelp(std::cerr);
    return kExitBadInput;
  }
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    PrintHelp(std::cout);
    return kExitOk;
  }
  for (const Subcommand& s : kSubcommands) {
    if (args[0] == s.name) return s.run({args.begin() + 1, args.end()});
  }
  std::cerr << "rgmt: unknown subcommand '" << args[0] << "' (see rgmt --help)\n";
  return kExitBadInput;
}

}  // namespace rgmt::deploy
