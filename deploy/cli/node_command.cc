// `rgmt node`: one cluster node's share of a run (deploy/launch/node.h), supervised as `rgmt train`
// supervises a local run. deploy/cluster/node.sh execs it on each node of an rgmt.sbatch job.

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <thread>

#include "common/config/config.h"
#include "common/protocol/process.h"
#include "common/protocol/protocol.h"
#include "common/util/flags.h"
#include "common/util/log.h"
#include "deploy/cli/commands.h"
#include "deploy/launch/launcher.h"
#include "deploy/launch/node.h"
#include "deploy/launch/supervisor.h"
#include "deploy/launch/trainer.h"

namespace rgmt::deploy {
namespace {

std::string Env(const char* name, const std::string& fallback = "") {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

// The integer in environment variable `name`, or `fallback` when unset; an error names it.
StatusOr<int64_t> EnvInt(const char* name, int64_t fallback) {
  const std::string v = Env(name);
  if (v.empty()) return fallback;
  char* end = nullptr;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (end == v.c_str() || *end != '\0') {
    return InvalidArgumentError(std::string(name) + " ('" + v + "') is not an integer");
  }
  return static_cast<int64_t>(n);
}

// This host's short name (as `hostname -s`: log names and messages).
std::string ShortHostName() {
  const std::string h = protocol::HostName();
  return h.substr(0, h.find('.'));
}

struct NodeFlags {
  std::string config_path, run_dir, from, bin_dir, learner_nodelist, listen, srun_mpi;
  std::vector<std::string> sets;
  int64_t node = -1, num_nodes = 0, head_actors = 0, actors_per_node = 0, learner_nodes = 1,
          iterations = -1;
  bool resume = false, quiet = false;
};

// The flags' defaults from the variables rgmt.sbatch exports; an error names the variable.
Status DefaultsFromEnvironment(NodeFlags& f) {
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  struct IntVar {
    const char* name;
    int64_t* value;
    int64_t fallback;
  };
  for (const IntVar& v :
       {IntVar{"SLURM_NODEID", &f.node, -1}, IntVar{"SLURM_JOB_NUM_NODES", &f.num_nodes, 0},
        IntVar{"RGMT_HEAD_ACTORS", &f.head_actors, 0},
        IntVar{"RGMT_ACTORS_PER_NODE", &f.actors_per_node, cores},
        IntVar{"RGMT_LEARNER_NODES", &f.learner_nodes, 1}}) {
    StatusOr<int64_t> n = EnvInt(v.name, v.fallback);
    if (!n.ok()) return n.status();
    *v.value = *n;
  }
  f.learner_nodelist = Env("RGMT_LEARNER_NODELIST");
  f.listen = Env("RGMT_DISCOVERY_LISTEN", "0.0.0.0");
  f.srun_mpi = Env("RGMT_SRUN_MPI", "pmix");
  f.bin_dir = Env("RGMT_BIN");
  if (const std::string n = Env("RGMT_NUM_ACTORS"); !n.empty())
    f.sets.push_back("runtime.num_actors=" + n);
  return OkStatus();
}

void AddFlags(FlagParser& flags, NodeFlags& f) {
  flags.AddString("config", &f.config_path, "run config (text format)", /*required=*/true);
  flags.AddRepeated("set", &f.sets, "override one config field (after RGMT_* variables)");
  flags.AddString("run-dir", &f.run_dir, "the run folder, on a filesystem every node shares",
                  /*required=*/true);
  flags.AddInt("node", &f.node, "this node's index in the job (from $SLURM_NODEID)");
  flags.AddInt("nodes", &f.num_nodes, "the job's nodes, 0: unchecked (from $SLURM_JOB_NUM_NODES)");
  flags.AddInt("head-actors", &f.head_actors, "actors on node 0 (from $RGMT_HEAD_ACTORS)");
  flags.AddInt("actors-per-node", &f.actors_per_node,
               "actors on each actor node (from $RGMT_ACTORS_PER_NODE)");
  flags.AddInt("learner-nodes", &f.learner_nodes,
               "nodes that run learner MPI ranks, the head first (from $RGMT_LEARNER_NODES)");
  flags.AddString("learner-nodelist", &f.learner_nodelist,
                  "their Slurm names, for srun --nodelist (from $RGMT_LEARNER_NODELIST)");
  flags.AddString("discovery-listen", &f.listen,
                  "the discovery server's listening address (from $RGMT_DISCOVERY_LISTEN)");
  flags.AddString("srun-mpi", &f.srun_mpi,
                  "srun --mpi for the learner ranks (from $RGMT_SRUN_MPI)");
  flags.AddString("bin-dir", &f.bin_dir,
                  "where rgmt-coordinator, rgmt-learner, rgmt-actor are (from $RGMT_BIN)");
  flags.AddInt("iterations", &f.iterations, "the learner's updates to run now");
  flags.AddString("from", &f.from, "Stage II: the Stage I checkpoint pi_base");
  flags.AddBool("resume", &f.resume, "the learner continues from RUN/checkpoints/latest.rgmtw");
  flags.AddBool("quiet", &f.quiet, "no progress lines on the head");
}

// The launch of this node's share; an error is bad input (exit 2).
StatusOr<LaunchOptions> NodeLaunch(const NodeFlags& f, const NodePlace& place,
                                   const config::RunConfig& cfg) {
  LaunchOptions lo;
  lo.config = cfg;
  lo.run_dir = f.run_dir;
  lo.iterations = f.iterations;
  lo.from_checkpoint = f.from;
  lo.resume = f.resume;
  lo.bin_dir = f.bin_dir;
  NodeShare& share = lo.share;
  share.head = place.kind == NodeKind::kHead;
  share.first_actor = place.first_actor;
  share.num_actors = place.num_actors;
  share.actor_log_suffix = "_" + ShortHostName();
  share.draw_nonce = false;
  share.config_name =
      share.head ? "config.textproto" : "logs/config.node" + std::to_string(f.node) + ".textproto";
  if (share.head && cfg.runtime().bus().transport() == config::UDP &&
      !cfg.runtime().bus().discovery_server().empty()) {
    StatusOr<std::vector<std::string>> server =
        DiscoveryServerCommand(cfg.runtime().bus().discovery_server(), f.listen);
    if (!server.ok()) return server.status();
    share.discovery_server = *server;
  }
  // A node without the head's roles is handed its actors' folder alone (security.h): its
  // processes never open the learner's or the coordinator's key.
  if (const std::string& sec = cfg.runtime().security().dir();
      !share.head && !sec.empty() && std::filesystem::is_directory(sec + "/actor")) {
    lo.config.mutable_runtime()->mutable_security()->set_dir(
        std::filesystem::absolute(sec + "/actor").lexically_normal().string());
  }
  if (share.head && f.learner_nodes > 1) {
    const std::string srun = FindInPath("srun");
    if (srun.empty()) return FailedPreconditionError("--learner-nodes > 1: srun is not on PATH");
    if (f.learner_nodelist.empty()) {
      return InvalidArgumentError("--learner-nodes > 1 needs --learner-nodelist");
    }
    share.learner_wrapper =
        SrunLearnerWrapper(srun, static_cast<int>(f.learner_nodes), f.learner_nodelist, f.srun_mpi);
  }
  return lo;
}

void ShowProgress(const std::string& line, bool) { std::cout << line << "\n" << std::flush; }

NodeLayout LayoutOf(const NodeFlags& f, const config::RunConfig& cfg) {
  NodeLayout layout;
  layout.node = static_cast<int>(f.node);
  layout.num_nodes = static_cast<int>(f.num_nodes);
  layout.num_actors = ResolveNumActors(cfg.runtime());
  layout.head_actors = static_cast<int>(f.head_actors);
  layout.actors_per_node = static_cast<int>(f.actors_per_node);
  layout.learner_nodes = static_cast<int>(f.learner_nodes);
  return layout;
}

// The node's last lines and exit code. The head decides the job (rgmt.sbatch: srun
// --kill-on-bad-exit=1): an actor node's actors that could not be restarted leave the run
// with fewer, as in `rgmt train` (exit 0); bad input ends the job.
int ReportEnd(const std::string& who, const NodePlace& place, bool head, const LaunchResult& r) {
  if (!head) {
    std::cout << who << ": " << place.num_actors << " actors done, " << r.actors_died << " died, "
              << r.restarts << " restarted\n";
    if (r.exit_code != 0 && r.exit_code != kExitBadInput) {
      std::cout << who << ": " << r.message << " (the run goes on without this node's actors)\n";
      return kExitOk;
    }
  }
  if (r.exit_code != 0) {
    std::cerr << who << ": " << r.message << "\n";
    return r.exit_code;
  }
  if (r.restarts > 0) std::cout << who << ": recovered from " << r.restarts << " restart(s)\n";
  return kExitOk;
}

}  // namespace

int NodeMain(const std::vector<std::string>& args) {
  NodeFlags f;
  if (Status s = DefaultsFromEnvironment(f); !s.ok()) {
    std::cerr << "rgmt node: " << s.message() << "\n";
    return kExitBadInput;
  }
  FlagParser flags(
      "rgmt node --config FILE --run-dir DIR [--node K] [learner flags]",
      "Runs one cluster node's share of a run (the layout of deploy/cluster/rgmt.sbatch, whose\n"
      "node.sh execs this on each node): node 0 the discovery server "
      "(runtime.bus.discovery_server),\n"
      "coordinator, learner and --head-actors actors; nodes 1 .. --learner-nodes - 1 nothing\n"
      "(the head's srun step runs their learner ranks); later nodes --actors-per-node actors.\n"
      "Each process is supervised as by `rgmt train`: restarted after a death up to\n"
      "runtime.supervision.max_restarts times (an actor with its id, the learner with --resume, "
      "the\n"
      "coordinator from run.db). Defaults come from the variables rgmt.sbatch exports (\"from\n"
      "$VAR\" below); RGMT_* config variables apply as for every process. Exit 0 when this\n"
      "node's processes ended with the run; else 1 (3 a full disk, 4 no progress) and one\n"
      "line naming the process, its exit and its log; 2 bad input.");
  AddFlags(flags, f);
  if (auto rc = ParseOrExit(flags, args, "node")) return *rc;
  std::vector<std::string> sets = protocol::EnvironmentOverrides();
  sets.insert(sets.end(), f.sets.begin(), f.sets.end());
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(f.config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt node: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  if (f.node < 0) {
    std::cerr << "rgmt node: --node is not given and SLURM_NODEID is not set (run under srun)\n";
    return kExitBadInput;
  }
  const NodeLayout layout = LayoutOf(f, *cfg);
  const std::string who = "rgmt: node " + std::to_string(f.node) + " (" + ShortHostName() + ")";
  StatusOr<NodePlace> place = PlaceNode(layout);
  StatusOr<LaunchOptions> lo =
      place.ok() ? NodeLaunch(f, *place, *cfg) : StatusOr<LaunchOptions>(place.status());
  if (!lo.ok()) {
    std::cerr << who << ": " << lo.status().message() << "\n";
    return kExitBadInput;
  }
  if (place->kind == NodeKind::kLearnerRank) {
    std::cout << who << ": a learner rank (node 0's step runs it)\n";
    return kExitOk;
  }
  lo->stop = InstallStopSignals();
  if (!f.quiet && lo->share.head) lo->progress = ShowProgress;
  return ReportEnd(who, *place, lo->share.head, LaunchLocal(*lo));
}

}  // namespace rgmt::deploy
