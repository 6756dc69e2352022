// `rgmt train`: Stage I or Stage II training from a run config.
#include <unistd.h>

#include <csignal>
#include <iostream>
#include <thread>

#include "common/config/config.h"
#include "common/util/flags.h"
#include "common/util/log.h"
#include "deploy/cli/commands.h"
#include "deploy/launch/launcher.h"
#include "deploy/launch/trainer.h"

namespace rgmt::deploy {
namespace {

// The in-process options as the launcher's (the fields they share).
LaunchOptions LaunchOptionsOf(const TrainOptions& o) {
  LaunchOptions lo;
  lo.config = o.config;
  lo.run_dir = o.run_dir;
  lo.iterations = o.iterations;
  lo.from_checkpoint = o.from_checkpoint;
  lo.resume = o.resume;
  lo.inspect_update = o.inspect_update;
  lo.stop = o.stop;
  return lo;
}

// The progress line: redrawn in place on a terminal, one line per change otherwise.
std::function<void(const std::string&, bool)> TerminalProgress(bool tty) {
  return [tty, last = std::string()](const std::string& line, bool final) mutable {
    if (tty) {
      std::cout << "\r\033[K" << line << (final ? "\n" : "") << std::flush;
    } else if (line != last) {
      std::cout << line << "\n" << std::flush;
    }
    last = line;
  };
}

// `rgmt train` as processes; the exit code.
int Launch(const LaunchOptions& lo) {
  const LaunchResult r = LaunchLocal(lo);
  if (r.exit_code != 0) {
    std::cerr << "rgmt train: " << r.message << "\n";
    return r.exit_code;
  }
  if (r.restarts > 0) {
    std::cout << "recovered from " << r.restarts << " process restart(s) (see " << lo.run_dir
              << "/logs)\n";
  }
  std::cout << "run folder: " << lo.run_dir << "\n";
  return kExitOk;
}

}  // namespace

int TrainMain(const std::vector<std::string>& args) {
  std::string config_path, run_dir, from;
  std::vector<std::string> sets;
  int64_t stage = 0, iterations = -1, actors = -1, inspect = -1, learner_ranks = 1;
  bool in_process = false, resume = false, quiet = false;
  std::string bin_dir;
  FlagParser flags(
      "rgmt train [--config FILE] [--set path=value]... [--run-dir DIR] [--stage 1|2 --from CKPT]",
      "Trains a tracking policy on the configured motions (Stage I: the generalist base policy;\n"
      "Stage II: PACE + STAR expansion from a Stage I checkpoint, on the mastered / challenging\n"
      "sets of `rgmt stratify`). Without --config, the embedded defaults with the shipped "
      "motions.\n"
      "Starts rgmt-coordinator, rgmt-learner and N rgmt-actor processes on this machine (their\n"
      "logs: RUN/logs/), or with --in-process the same parts as threads of this process.\n"
      "Writes RUN/config.textproto, run.db, metrics.csv, TensorBoard events and checkpoints/.\n"
      "Ctrl-C stops after the current update, writes a checkpoint and exits 0 (twice: kill).\n"
      "Exit 1 if a process died; for a cluster see the README's \"Cluster\" section.");
  flags.AddString("config", &config_path, "run config (text format)");
  flags.AddRepeated("set", &sets, "override one config field, e.g. --set ppo.max_iterations=50");
  flags.AddString("run-dir", &run_dir, "run folder (default runs/<run_id>)");
  flags.AddInt("stage", &stage,
               "1 or 2 (default: the config's stage); 2 sets variant FULL unless configured");
  flags.AddString("from", &from, "Stage II: the Stage I checkpoint pi_base");
  flags.AddInt("iterations", &iterations, "updates to run now (default: up to ppo.max_iterations)");
  flags.AddInt("actors", &actors, "actor processes (default runtime.num_actors; 0 = one per core)");
  flags.AddBool("in-process", &in_process,
                "coordinator, learner and actors as threads of this process");
  flags.AddInt(
      "learner-ranks", &learner_ranks,
      "learner MPI ranks on this machine (mpirun -n K rgmt-learner); same bits as 1 [default 1]");
  flags.AddString("bin-dir", &bin_dir,
                  "where rgmt-coordinator, rgmt-learner, rgmt-actor are (default: beside rgmt)");
  flags.AddBool("resume", &resume, "continue from RUN/checkpoints/latest.rgmtw");
  flags.AddInt("inspect-update", &inspect,
               "write update N's PACE/STAR internals to RUN/inspect_N.json");
  flags.AddBool("quiet", &quiet, "no progress lines");
  if (auto rc = ParseOrExit(flags, args, "train")) return *rc;
  if (stage == 2) {
    // The file's variant is Stage I's; FULL unless a --set chooses another Stage II variant.
    sets.insert(sets.begin(), {"stage=STAGE_2", "variant=FULL"});
  } else if (stage != 0 && stage != 1) {
    std::cerr << "rgmt train: --stage (" << stage << ") must be 1 or 2\n";
    return kExitBadInput;
  }
  if (learner_ranks < 1) {
    std::cerr << "rgmt train: --learner-ranks (" << learner_ranks << ") must be >= 1\n";
    return kExitBadInput;
  }
  if (learner_ranks > 1 && in_process) {
    std::cerr << "rgmt train: --learner-ranks runs rgmt-learner under mpirun; it does not go with "
                 "--in-process\n";
    return kExitBadInput;
  }
  if (actors >= 0) sets.push_back("runtime.num_actors=" + std::to_string(actors));
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt train: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  TrainOptions o;
  o.config = *cfg;
  o.run_dir = run_dir.empty() ? "runs/" + cfg->run_id() : run_dir;
  o.iterations = iterations;
  o.from_checkpoint = from;
  o.resume = resume;
  o.inspect_update = inspect;
  if (!quiet) o.progress = [](const std::string& line) { RGMT_LOG(INFO) << line; };
  o.stop = InstallStopSignals();
  if (!in_process) {
    LaunchOptions lo = LaunchOptionsOf(o);
    lo.num_actors = actors > 0 ? static_cast<int>(actors) : 0;
    lo.learner_ranks = static_cast<int>(learner_ranks);
    lo.bin_dir = bin_dir;
    if (!quiet) lo.progress = TerminalProgress(::isatty(STDOUT_FILENO));
    return Launch(lo);
  }
  const Status s = TrainInProcess(o);
  if (!s.ok()) {
    std::cerr << "rgmt train: " << s.message() << "\n";
    return ExitCodeFor(s);
  }
  std::cout << "run folder: " << o.run_dir << "\n";
  return kExitOk;
}

}  // namespace rgmt::deploy
