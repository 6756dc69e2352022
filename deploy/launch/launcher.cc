#include "deploy/launch/launcher.h"

#include <signal.h>
#include <unistd.h>

#include <google/protobuf/text_format.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "common/bus/fastdds_workarounds.h"
#include "common/bus/make_bus.h"
#include "common/bus/security.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "common/util/log.h"
#include "deploy/launch/supervisor.h"
#include "deploy/launch/trainer.h"
#include "learner/learner_ranks.h"

namespace rgmt::deploy {
namespace {

// " (DDS domain N)" for a DDS transport, "" in process.
std::string BusDomainNote(const config::RuntimeConfig& runtime, const std::string& run_id) {
  const StatusOr<bus::DdsBusOptions> o = bus::DdsBusOptionsFromConfig(runtime, run_id);
  return o.ok() ? " (DDS domain " + std::to_string(o->domain_id) + ")" : "";
}

std::string SelfDir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? "." : exe.parent_path().string();
}

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

// What a local run starts from: its config as written to RUN/config.textproto, where the
// process binaries are, the updates it starts from and ends at, and the learner's MPI wrapper.
struct RunPlan {
  config::RunConfig cfg;
  std::string dir;
  std::string cfg_path;
  std::string bin;
  int num_actors = 0;   // the run's
  int first_actor = 0;  // the actors here: first_actor .. + local_actors - 1
  int local_actors = 0;
  int64_t start_iteration = 0;
  int64_t target = 0;
  std::vector<std::string> mpirun;  // the learner's wrapper; empty: it runs as one process
};

// The actors of the run and of this machine's share.
Status PlaceActors(const LaunchOptions& options, RunPlan& plan) {
  config::RunConfig& cfg = plan.cfg;
  if (options.num_actors > 0) cfg.mutable_runtime()->set_num_actors(options.num_actors);
  plan.num_actors = ResolveNumActors(cfg.runtime());
  cfg.mutable_runtime()->set_num_actors(plan.num_actors);
  plan.first_actor = options.share.first_actor;
  plan.local_actors = options.share.num_actors < 0 ? plan.num_actors : options.share.num_actors;
  if (plan.first_actor < 0 || plan.first_actor + plan.local_actors > plan.num_actors) {
    return InvalidArgumentError("actors " + std::to_string(plan.first_actor) + " .. " +
                                std::to_string(plan.first_actor + plan.local_actors - 1) +
                                " are not among the run's " + std::to_string(plan.num_actors) +
                                " (runtime.num_actors)");
  }
  return OkStatus();
}

// The run's identity on the bus and its DDS domain: the nonce of a security folder made for
// one run (rgmt security init --run-id), else a fresh one unless given (another run of this
// config, on this machine or this domain, never meets it; a nonce given with --set is kept, to
// join a run on purpose); on shared memory, a domain no other user's processes hold
// (fastdds_workarounds.h, ForeignShmOwner), fixed here for every child.
Status SetBusIdentity(const NodeShare& share, config::RunConfig& cfg) {
  if (const std::string& sec = cfg.runtime().security().dir(); !sec.empty()) {
    StatusOr<std::string> bound = bus::SecurityRunOf(sec);
    if (!bound.ok())
      return InvalidArgumentError("runtime.security.dir: " + bound.status().message());
    const size_t dot = bound->rfind('.');
    if (!bound->empty() && cfg.runtime().run_nonce().empty() && dot != std::string::npos &&
        bound->substr(0, dot) == cfg.run_id()) {
      cfg.mutable_runtime()->set_run_nonce(bound->substr(dot + 1));
    }
    if (!bound->empty() && *bound != bus::BusRunId(cfg.runtime(), cfg.run_id())) {
      return InvalidArgumentError("runtime.security.dir " + sec + " is for run '" + *bound +
                                  "', this run is '" + bus::BusRunId(cfg.runtime(), cfg.run_id()) +
                                  "' (set run_id to the folder's, or make a folder for this run)");
    }
  }
  if (share.draw_nonce && cfg.runtime().run_nonce().empty())
    cfg.mutable_runtime()->set_run_nonce(bus::NewRunNonce());
  const config::Transport transport = cfg.runtime().bus().transport();
  if ((transport == config::SHM || transport == config::TRANSPORT_UNSET) &&
      cfg.runtime().bus().dds_domain_id() < 0) {
    cfg.mutable_runtime()->mutable_bus()->set_dds_domain_id(bus::DomainOfThisUser(
        bus::RunDomainId(bus::BusRunId(cfg.runtime(), cfg.run_id())), "/dev/shm", ::getuid()));
  }
  return OkStatus();
}

// What this machine runs must be there: the security files of its roles (exit 2 at once, not
// a child's failure; the children, another working folder under mpirun, get the folder as an
// absolute path) and the process binaries.
Status CheckLocalFiles(const LaunchOptions& options, RunPlan& plan) {
  std::vector<std::string> roles, exes;
  if (options.share.head) {
    roles = {"coordinator", "learner"};
    exes = {"rgmt-coordinator", "rgmt-learner"};
  }
  if (plan.local_actors > 0) {
    roles.push_back("actor");
    exes.push_back("rgmt-actor");
  }
  if (const std::string sec = plan.cfg.runtime().security().dir(); !sec.empty()) {
    for (const std::string& role : roles) {
      if (auto f = bus::FindSecurityFiles(sec, role); !f.ok()) {
        return InvalidArgumentError("runtime.security.dir: " + f.status().message());
      }
    }
    plan.cfg.mutable_runtime()->mutable_security()->set_dir(
        std::filesystem::absolute(sec).lexically_normal().string());
  }
  plan.bin = options.bin_dir.empty() ? SelfDir() : options.bin_dir;
  for (const std::string& exe : exes) {
    if (::access((plan.bin + "/" + exe).c_str(), X_OK) != 0) {
      return InvalidArgumentError(
          plan.bin + "/" + exe +
          " is missing or not executable (build the project, or pass --bin-dir)");
    }
  }
  return OkStatus();
}

// The learner's wrapper: the node's own (srun), or mpirun from PATH (or $RGMT_MPIRUN) for
// --learner-ranks.
Status PlanLearnerRanks(const LaunchOptions& options, RunPlan& plan) {
  if (!options.share.learner_wrapper.empty()) {
    plan.mpirun = options.share.learner_wrapper;
    return OkStatus();
  }
  if (options.learner_ranks <= 1) return OkStatus();
  if (!learner::LearnerRanks::Available()) {
    return InvalidArgumentError("--learner-ranks " + std::to_string(options.learner_ranks) +
                                ": this build has no MPI (install libopenmpi-dev and rebuild; "
                                "deploy/install-deps.sh does)");
  }
  plan.mpirun = learner::LocalMpirunCommand(options.learner_ranks);
  const std::string found = FindInPath(plan.mpirun.front());
  if (found.empty()) {
    return InvalidArgumentError("--learner-ranks: '" + plan.mpirun.front() +
                                "' is not on PATH (Debian: openmpi-bin)");
  }
  plan.mpirun.front() = found;
  return OkStatus();
}

// The run's config made concrete (actors, nonce, domain, absolute security folder) and
// written, the updates it starts from and ends at; an error is bad input (exit 2).
StatusOr<RunPlan> PlanRun(const LaunchOptions& options) {
  RunPlan plan;
  plan.cfg = options.config;
  if (plan.cfg.runtime().bus().transport() == config::INPROCESS) {
    return InvalidArgumentError(
        "runtime.bus.transport is INPROCESS: use `rgmt train --in-process` for one process");
  }
  RGMT_RETURN_IF_ERROR(PlaceActors(options, plan));
  RGMT_RETURN_IF_ERROR(SetBusIdentity(options.share, plan.cfg));
  RGMT_RETURN_IF_ERROR(CheckLocalFiles(options, plan));
  plan.dir = options.run_dir;
  if (Status s = MakeDirs(plan.dir + "/logs"); !s.ok()) return InvalidArgumentError(s.message());
  std::string text;
  google::protobuf::TextFormat::PrintToString(plan.cfg, &text);
  plan.cfg_path = plan.dir + "/" + options.share.config_name;
  if (Status s = WriteFileAtomic(plan.cfg_path, text); !s.ok())
    return InvalidArgumentError(s.message());
  // The iteration the run starts from, for "update i/target".
  if (options.share.head && options.resume && std::filesystem::exists(plan.dir + "/run.db")) {
    if (auto db = store::RunDb::Open(plan.dir + "/run.db", store::Mode::kReadOnly); db.ok()) {
      if (auto last = (*db)->LastIteration(); last.ok() && last->has_value()) {
        plan.start_iteration = (*last)->iteration;
      }
    }
  }
  plan.target = options.iterations >= 0 ? plan.start_iteration + options.iterations
                                        : plan.cfg.ppo().max_iterations();
  RGMT_RETURN_IF_ERROR(PlanLearnerRanks(options, plan));
  return plan;
}

// The progress line, read from RUN/run.db: update i/target, samples/s, episode length, the
// share of episodes that reached their clip's end, the last from-frame-0 evaluation, rho_bar,
// lambda_con, actors alive and restarts.
class ProgressLine {
 public:
  ProgressLine(const RunPlan& plan, const LaunchOptions& options)
      : plan_(plan), options_(options) {}

  // Reads run.db (once it exists) and shows the line when it changed with a new update, or
  // when `final`.
  void Refresh(bool final, int restarts) {
    if (!db_ && std::filesystem::exists(plan_.dir + "/run.db")) {
      if (auto d = store::RunDb::Open(plan_.dir + "/run.db", store::Mode::kReadOnly); d.ok())
        db_ = std::move(*d);
    }
    if (!db_) return;
    auto last = db_->LastIteration();
    auto actors = db_->ListActors();
    if (!last.ok() || !actors.ok()) return;
    int alive = 0;
    for (const store::ActorRow& a : *actors) alive += a.state == store::ActorState::kAlive;
    std::string l = last->has_value() ? UpdateText(**last) : std::string("starting");
    l += " | actors " + std::to_string(alive) + "/" + std::to_string(plan_.num_actors) + " alive";
    if (restarts > 0) l += " | restarts " + std::to_string(restarts);
    const int64_t now_it = last->has_value() ? (**last).iteration : 0;
    if (last->has_value()) last_iteration_ = now_it;
    if (options_.progress && (l != line_ || final) &&
        (now_it != shown_iteration_ || final || line_.empty())) {
      options_.progress(l, final);
      shown_iteration_ = now_it;
    }
    line_ = l;
  }
  int64_t last_iteration() const { return last_iteration_; }
  const std::string& line() const { return line_; }

 private:
  std::string UpdateText(const store::IterationRow& it) {
    auto opt = [](const std::optional<double>& v, const char* fmt) {
      return v ? Fmt(fmt, *v) : std::string("-");
    };
    // clip_end: the share of training episodes that reached their clip's end from a sampled
    // start bin; eval: success from frame 0 (the paper's metric) at the last evaluation.
    if (it.generalist_success) {
      last_eval_ = " | eval " + Fmt("%.0f", 100.0 * *it.generalist_success) + " % @" +
                   std::to_string(it.iteration);
    }
    return "update " + std::to_string(it.iteration) + "/" + std::to_string(plan_.target) + " | " +
           opt(it.samples_per_s, "%.0f") + " samples/s | ep_len " +
           opt(it.mean_episode_length, "%.0f") + " | clip_end " + opt(it.success_rate, "%.2f") +
           last_eval_ + " | rho_bar " + opt(it.rho_bar, "%.3f") + " | lambda_con " +
           opt(it.lambda_con, "%.2f");
  }

  const RunPlan& plan_;
  const LaunchOptions& options_;
  std::unique_ptr<store::RunDb> db_;
  int64_t shown_iteration_ = -1;
  int64_t last_iteration_ = 0;
  std::string line_;
  std::string last_eval_;  // the latest from-frame-0 evaluation seen (eval.every_updates)
};

// The restart policy of a machine's share. Where the learner does not run, an actor whose
// learner is gone (exit 5, runtime.timing.peer_lost_s) is not restarted: nothing here brings the
// learner back, and the head restarts its learner well inside that bound.
RestartPolicy PolicyFor(const NodeShare& share, const config::RuntimeConfig& runtime) {
  RestartPolicy policy = RestartPolicy::FromConfig(runtime);
  if (!share.head) policy.final_exit_codes.push_back(5);
  return policy;
}

// One local run: the coordinator, the learner and the actors under a Supervisor, and what
// each one's end means for the run (module comment of launcher.h).
class LocalRun {
 public:
  LocalRun(const LaunchOptions& options, RunPlan plan)
      : options_(options),
        plan_(std::move(plan)),
        rt_(plan_.cfg.runtime()),
        supervisor_(PolicyFor(options.share, rt_)),
        progress_(plan_, options_) {}

  LaunchResult Run() {
    if (Status s = StartAll(); !s.ok()) {
      StopAll(10, SIGKILL);
      result_.exit_code = 1;
      result_.message = s.message();
      return result_;
    }
    while (supervisor_.AnyRunning() || supervisor_.AnyPendingRestart()) Step();
    Refresh(true);
    if (const size_t n = supervisor_.RemoveLeftoverShm(); n > 0) {
      RGMT_LOG(INFO) << "removed " << n << " shared-memory files of this run's processes";
    }
    if (failed_) {
      if (result_.exit_code == 0) result_.exit_code = 1;
      result_.message = first_failure_;
    }
    return result_;
  }

 private:
  // One pass of the supervision loop, every 200 ms.
  void Step() {
    EndAnOrphanedLearner();
    HonourAStopRequest();
    for (Child* c : supervisor_.Reap()) OnExit(*c);
    if (!stopping_)
      supervisor_.StartDueRestarts([this](Child& c, const Status&) { NoteFailure(c, false); });
    Refresh(false);
    WarnIfStalled();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }

  // `exe` (a binary beside rgmt) with `args` after --config, under the MPI wrapper if given.
  ChildSpec Spec(std::string name, ChildRole role, const std::string& exe,
                 std::vector<std::string> args, const std::string& log_name,
                 const std::vector<std::string>& wrapper = {}) const {
    ChildSpec spec;
    spec.name = std::move(name);
    spec.role = role;
    spec.log_path = plan_.dir + "/logs/" + log_name + ".log";
    args.insert(args.begin(), {"--config", plan_.cfg_path});
    spec.path = plan_.bin + "/" + exe;
    if (!wrapper.empty()) {
      args.insert(args.begin(), spec.path);
      args.insert(args.begin(), wrapper.begin() + 1, wrapper.end());
      spec.path = wrapper.front();
    }
    spec.args = std::move(args);
    return spec;
  }

  ChildSpec LearnerSpec() const {
    std::vector<std::string> args = {"--run-dir", plan_.dir, "--quiet"};
    if (options_.iterations >= 0)
      args.insert(args.end(), {"--iterations", std::to_string(options_.iterations)});
    if (!options_.from_checkpoint.empty())
      args.insert(args.end(), {"--from", options_.from_checkpoint});
    if (options_.resume) args.push_back("--resume");
    if (options_.inspect_update >= 0) {
      args.insert(args.end(), {"--inspect-update", std::to_string(options_.inspect_update)});
    }
    ChildSpec spec =
        Spec("learner", ChildRole::kLearner, "rgmt-learner", args, "learner", plan_.mpirun);
    // A restarted learner continues from its last checkpoint (or starts as the first did
    // when it had none) up to the run's target.
    std::vector<std::string> rest = {"--run-dir", plan_.dir, "--quiet",
                                     "--resume",  "--until", std::to_string(plan_.target)};
    if (!options_.from_checkpoint.empty())
      rest.insert(rest.end(), {"--from", options_.from_checkpoint});
    spec.restart_args =
        Spec("learner", ChildRole::kLearner, "rgmt-learner", rest, "learner", plan_.mpirun).args;
    spec.restart_note = "with --resume from its last checkpoint";
    return spec;
  }

  ChildSpec DiscoverySpec() const {
    ChildSpec spec;
    spec.name = "discovery server";
    spec.role = ChildRole::kDiscovery;
    spec.path = share().discovery_server.front();
    spec.args.assign(share().discovery_server.begin() + 1, share().discovery_server.end());
    spec.log_path = plan_.dir + "/logs/discovery.log";
    return spec;
  }

  Status StartAll() {
    if (share().head) {
      if (!share().discovery_server.empty())
        RGMT_RETURN_IF_ERROR(supervisor_.Start(DiscoverySpec()));
      RGMT_RETURN_IF_ERROR(
          supervisor_.Start(Spec("coordinator", ChildRole::kCoordinator, "rgmt-coordinator",
                                 {"--run-dir", plan_.dir}, "coordinator")));
      RGMT_RETURN_IF_ERROR(supervisor_.Start(LearnerSpec()));
    }
    for (int a = plan_.first_actor; a < plan_.first_actor + plan_.local_actors; ++a) {
      const std::string id = std::to_string(a), log = "actor_" + id + share().actor_log_suffix;
      ChildSpec spec =
          Spec("actor " + id, ChildRole::kActor, "rgmt-actor", {"--actor-id", id}, log);
      // A restart joins a running run: if its learner is gone by then, it ends (exit 5).
      spec.restart_args =
          Spec("actor " + id, ChildRole::kActor, "rgmt-actor", {"--actor-id", id, "--rejoin"}, log)
              .args;
      RGMT_RETURN_IF_ERROR(supervisor_.Start(std::move(spec)));
    }
    const config::RunConfig& cfg = plan_.cfg;
    const std::string ranks =
        !share().learner_wrapper.empty()
            ? " (under " + share().learner_wrapper.front() + ")"
            : (options_.learner_ranks > 1
                   ? " (" + std::to_string(options_.learner_ranks) + " MPI ranks)"
                   : "");
    RGMT_LOG(INFO) << "started "
                   << (share().head
                           ? std::string(
                                 share().discovery_server.empty() ? "" : "a discovery server, ") +
                                 "coordinator, learner" + ranks + " and "
                           : std::string())
                   << plan_.local_actors << " actor(s) on bus topics "
                   << bus::FullTopicName(bus::BusRunId(cfg.runtime(), cfg.run_id()), "*")
                   << BusDomainNote(cfg.runtime(), cfg.run_id()) << "; logs in " << plan_.dir
                   << "/logs";
    return OkStatus();
  }

  const NodeShare& share() const { return options_.share; }

  // The progress line: the head's (run.db is the coordinator's, on the head's disk).
  void Refresh(bool final) {
    if (!share().head) return;
    progress_.Refresh(final, result_.restarts);
    result_.last_iteration = progress_.last_iteration();
  }

  bool Restart(Child& c) { return !stopping_ && supervisor_.ScheduleRestart(c); }

  // Stops every child: SIGTERM, `grace_s` for them to exit, `then` to those left, 5 s more,
  // SIGKILL. The discovery server goes last (StopDiscoveryServer).
  void StopAll(double grace_s, int then) {
    stopping_ = true;
    supervisor_.CancelRestarts();
    const auto peers = [](const Child& c) { return c.spec.role != ChildRole::kDiscovery; };
    supervisor_.Signal(SIGTERM, peers);
    supervisor_.WaitAll(grace_s, then, peers);
    supervisor_.WaitAll(5, SIGKILL, peers);
    StopDiscoveryServer();
  }

  // A run that failed keeps its discovery server up for two DDS leases more: the other nodes
  // learn the loss of this node's processes from it alone (Fast DDS's discovery-server
  // clients do not watch each other's leases), and only then do their actors count
  // runtime.timing.peer_lost_s towards an exit. Without it they resend to a dead learner forever.
  void StopDiscoveryServer() {
    if (!supervisor_.Running(ChildRole::kDiscovery)) return;
    const auto server = [](const Child& c) { return c.spec.role == ChildRole::kDiscovery; };
    if (failed_) {
      const double linger = 2 * rt_.bus().lease_duration_s() + 1;
      RGMT_LOG(INFO) << "keeping the discovery server " << Fmt("%.0f", linger)
                     << " s more, for the other nodes to see this node's processes gone";
      supervisor_.WaitAll(linger, SIGTERM, server);
    } else {
      supervisor_.Signal(SIGTERM, server);
    }
    supervisor_.WaitAll(5, SIGKILL, server);
  }

  void NoteFailure(const Child& c, bool with_tail) {
    failed_ = true;
    if (first_failure_.empty()) {
      first_failure_ = "rgmt-" + c.spec.name + " " + DescribeStatus(c.status) + "; " +
                       c.spec.log_path +
                       (with_tail ? ":\n" + TailOfFile(c.spec.log_path, 6) : std::string());
    }
  }

  // Exit 2 before the first update is the run's bad input.
  void TakeBadInputCode(const Child& c) {
    if (ExitCodeOf(c.status) == 2 && result_.last_iteration == 0) result_.exit_code = 2;
  }

  void OnExit(Child& c) {
    switch (c.spec.role) {
      case ChildRole::kLearner:
        return OnLearnerExit(c);
      case ChildRole::kActor:
        return OnActorExit(c);
      case ChildRole::kCoordinator:
        return OnCoordinatorExit(c);
      case ChildRole::kDiscovery:
        return OnDiscoveryExit(c);
    }
  }

  // A clean exit is the end of the run: the others follow its STOP; then they are told. So is
  // a death after the last update once the coordinator has followed the STOP (found by
  // resume_identity_test: a restart would wait for a table from nobody).
  void OnLearnerExit(Child& c) {
    Refresh(false);
    const bool done = share().head && result_.last_iteration >= plan_.target &&
                      !supervisor_.Running(ChildRole::kCoordinator) && coordinator_gone_at_ >= 0;
    if (done && !ExitedCleanly(c.status)) {
      RGMT_LOG(WARNING) << "the learner died (" << DescribeStatus(c.status)
                        << ") after the run's last update (" << plan_.target
                        << ") and its STOP: the run is complete";
    }
    if (ExitedCleanly(c.status) || done) {
      stopping_ = true;
      supervisor_.CancelRestarts();
      supervisor_.Signal(SIGTERM, ChildRole::kDiscovery);  // the peers have matched already
      supervisor_.WaitAll(15, SIGTERM);
      supervisor_.WaitAll(5, SIGKILL);
    } else if (Restart(c)) {
      ++result_.restarts;
    } else {
      NoteFailure(c, true);
      TakeBadInputCode(c);
      if (const int code = ExitCodeOf(c.status); code == 3 || code == 4) result_.exit_code = code;
      StopAll(15, SIGTERM);
    }
  }

  // An actor that cannot be restarted is reported; the run goes on with the others.
  void OnActorExit(Child& c) {
    if (ExitedCleanly(c.status)) return;
    ++result_.actors_died;
    if (Restart(c)) {
      ++result_.restarts;
    } else if (!stopping_) {
      NoteFailure(c, false);
      RGMT_LOG(WARNING) << c.spec.name << " died (" << DescribeStatus(c.status)
                        << "); the run goes on without it; see " << c.spec.log_path;
    }
  }

  // The coordinator exits cleanly after the learner's STOP (possibly a moment before the
  // learner itself is gone); any other end it cannot recover from stops the run.
  void OnCoordinatorExit(Child& c) {
    const bool learner_running = supervisor_.Running(ChildRole::kLearner);
    if (ExitedCleanly(c.status)) {
      if (learner_running) coordinator_gone_at_ = SteadySeconds();
    } else if (Restart(c)) {
      ++result_.restarts;
    } else if (!stopping_ || !learner_running) {
      NoteFailure(c, true);
      TakeBadInputCode(c);
      if (ExitCodeOf(c.status) == 3) result_.exit_code = 3;  // run.db's disk is full
      StopAll(60, SIGKILL);
    }
  }

  // The discovery server runs until the run ends; the other nodes cannot find the head
  // without it.
  void OnDiscoveryExit(Child& c) {
    if (stopping_) return;
    if (Restart(c)) {
      ++result_.restarts;
    } else {
      NoteFailure(c, true);
      StopAll(15, SIGTERM);
    }
  }

  // The coordinator ended cleanly while the learner runs on: a STOP the learner did not send
  // (another run with this bus id), so nobody feeds the learner.
  void EndAnOrphanedLearner() {
    if (coordinator_gone_at_ < 0 || stopping_ || !supervisor_.Running(ChildRole::kLearner) ||
        SteadySeconds() - coordinator_gone_at_ <= rt_.supervision().orphaned_learner_timeout_s()) {
      return;
    }
    stopping_ = true;
    failed_ = true;
    supervisor_.CancelRestarts();
    first_failure_ =
        "the coordinator stopped " + Fmt("%.0f", rt_.supervision().orphaned_learner_timeout_s()) +
        " s ago but the learner did not end the run: a STOP on this run's control topic came from "
        "elsewhere (another run with bus id '" +
        bus::BusRunId(rt_, plan_.cfg.run_id()) +
        "' on this bus: was runtime.run_nonce given to two runs?); stopped the learner";
    RGMT_LOG(ERROR) << first_failure_;
    supervisor_.Signal(SIGTERM, ChildRole::kLearner);
  }

  // Ctrl-C: the learner checkpoints and ends the run (or, when it is down, everyone stops).
  void HonourAStopRequest() {
    if (stopping_ || options_.stop == nullptr || !options_.stop->load()) return;
    stopping_ = true;
    supervisor_.CancelRestarts();
    if (supervisor_.Running(ChildRole::kLearner)) {
      RGMT_LOG(INFO) << "stopping: the learner checkpoints and ends the run";
      supervisor_.Signal(SIGTERM, ChildRole::kLearner);
    } else {
      RGMT_LOG(INFO) << "stopping (the learner is down: its last checkpoint stands)";
      supervisor_.Signal(SIGTERM);
    }
  }

  // No new update for runtime.supervision.stall_warning_s: say so (once per period), with who
  // is alive.
  void WarnIfStalled() {
    if (!share().head) return;
    if (result_.last_iteration != stall_iteration_) {
      stall_iteration_ = result_.last_iteration;
      stall_since_ = SteadySeconds();
    } else if (!stopping_ && SteadySeconds() - stall_since_ > rt_.supervision().stall_warning_s()) {
      stall_since_ = SteadySeconds();
      RGMT_LOG(WARNING) << "no new update for " << Fmt("%.0f", rt_.supervision().stall_warning_s())
                        << " s (at update " << result_.last_iteration << "; " << progress_.line()
                        << "); see " << plan_.dir << "/logs/learner.log";
    }
  }

  const LaunchOptions& options_;
  const RunPlan plan_;
  const config::RuntimeConfig& rt_;
  Supervisor supervisor_;
  ProgressLine progress_;
  LaunchResult result_;
  bool stopping_ = false;
  bool failed_ = false;
  std::string first_failure_;
  double coordinator_gone_at_ = -1;  // steady seconds of the coordinator's clean exit
  int64_t stall_iteration_ = -1;
  double stall_since_ = SteadySeconds();
};

}  // namespace

LaunchResult LaunchLocal(const LaunchOptions& options) {
  StatusOr<RunPlan> plan = PlanRun(options);
  if (!plan.ok()) {
    LaunchResult result;
    result.exit_code = 2;
    result.message = plan.status().message();
    return result;
  }
  return LocalRun(options, std::move(*plan)).Run();
}

}  // namespace rgmt::deploy
