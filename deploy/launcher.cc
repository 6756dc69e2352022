#include "deploy/launcher.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <google/protobuf/text_format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "common/bus/make_bus.h"
#include "common/bus/security.h"
#include "common/bus/shm_cleanup.h"
#include "common/store/run_db.h"
#include "common/util/files.h"
#include "common/util/log.h"
#include "deploy/trainer.h"
#include "learner/learner_ranks.h"

namespace rgmt::deploy {
namespace {

// " (DDS domain N)" for a DDS transport, "" in process.
std::string BusDomainNote(const config::RuntimeConfig& runtime, const std::string& run_id) {
  const StatusOr<bus::DdsBusOptions> o = bus::DdsBusOptionsFromConfig(runtime, run_id);
  return o.ok() ? " (DDS domain " + std::to_string(o->domain_id) + ")" : "";
}

using Clock = std::chrono::steady_clock;

struct Child {
  std::string name;      // "learner", "coordinator", "actor 3"
  std::string log_path;
  std::string path;      // what was exec'd, and its arguments (to start it again)
  std::vector<std::string> args;
  pid_t pid = -1;
  bool running = false;
  bool is_actor = false;
  int status = 0;        // waitpid status once exited
  int restarts = 0;      // times started again after dying
  double restart_at = -1;  // steady seconds of a pending restart, or -1
};

double SteadyNow() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}
bool Clean(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

std::string SelfDir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? "." : exe.parent_path().string();
}

// The last `n` lines of a log, for error messages.
std::string Tail(const std::string& path, int n) {
  StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) return "";
  size_t pos = text->size();
  for (int i = 0; i <= n && pos > 0; ++i) {
    pos = text->rfind('\n', pos - 1);
    if (pos == std::string::npos) {
      pos = 0;
      break;
    }
  }
  return text->substr(pos == 0 ? 0 : pos + 1);
}

// `name` if it has a '/', else the first executable `name` on $PATH; "" if none.
std::string FindInPath(const std::string& name) {
  if (name.find('/') != std::string::npos) return ::access(name.c_str(), X_OK) == 0 ? name : "";
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/bin:/bin";
  for (size_t b = 0, e; b <= dirs.size(); b = e + 1) {
    e = dirs.find(':', b);
    if (e == std::string::npos) e = dirs.size();
    const std::string candidate = (e > b ? dirs.substr(b, e - b) : std::string(".")) + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

// fork + exec with stdout / stderr appended to `log_path`, stdin from /dev/null, in process
// group `pgid` (0: a new group led by the child), SIGTERM when the launcher dies.
StatusOr<pid_t> Spawn(const std::string& exe, const std::vector<std::string>& args, const std::string& log_path,
                      pid_t pgid) {
  std::vector<std::string> all = {exe};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) return InternalError(log_path + ": " + std::strerror(errno));
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    if (null_fd >= 0) ::close(null_fd);
    return InternalError(std::string("fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, pgid);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(1);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  ::setpgid(pid, pgid == 0 ? pid : pgid);
  ::close(log_fd);
  if (null_fd >= 0) ::close(null_fd);
  return pid;
}

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

}  // namespace

LaunchResult LaunchLocal(const LaunchOptions& options) {
  LaunchResult result;
  auto fail = [&](int code, std::string message) {
    result.exit_code = code;
    result.message = std::move(message);
    return result;
  };
  config::RunConfig cfg = options.config;
  if (cfg.runtime().transport() == config::INPROCESS) {
    return fail(2, "runtime.transport is INPROCESS: use `rgmt train --in-process` for one process");
  }
  if (options.num_actors > 0) cfg.mutable_runtime()->set_num_actors(options.num_actors);
  const int num_actors = ResolveNumActors(cfg.runtime());
  cfg.mutable_runtime()->set_num_actors(num_actors);
  // The run's own identity on the bus: another run of this config (on this machine or this
  // DDS domain) never meets it. A nonce given with --set is kept (to join a run on purpose).
  if (cfg.runtime().run_nonce().empty()) cfg.mutable_runtime()->set_run_nonce(bus::NewRunNonce());
  // A secured run: every role's files are there (exit 2 at once, not a child's failure), and
  // the children (another working folder under mpirun) get the folder as an absolute path.
  if (const std::string& sec = cfg.runtime().security_dir(); !sec.empty()) {
    for (const char* role : {"coordinator", "learner", "actor"}) {
      if (auto f = bus::FindSecurityFiles(sec, role); !f.ok()) return fail(2, "runtime.security_dir: " + f.status().message());
    }
    cfg.mutable_runtime()->set_security_dir(std::filesystem::absolute(sec).lexically_normal().string());
  }
  const std::string& dir = options.run_dir;
  if (Status s = MakeDirs(dir + "/logs"); !s.ok()) return fail(2, s.message());
  std::string text;
  google::protobuf::TextFormat::PrintToString(cfg, &text);
  const std::string cfg_path = dir + "/config.textproto";
  if (Status s = WriteFileAtomic(cfg_path, text); !s.ok()) return fail(2, s.message());

  const std::string bin = options.bin_dir.empty() ? SelfDir() : options.bin_dir;
  for (const char* exe : {"rgmt-coordinator", "rgmt-learner", "rgmt-actor"}) {
    if (::access((bin + "/" + exe).c_str(), X_OK) != 0) {
      return fail(2, bin + "/" + exe + " is missing or not executable (build the project, or pass --bin-dir)");
    }
  }
  // The iteration the run starts from, for "update i/target".
  int64_t start_iteration = 0;
  if (options.resume && std::filesystem::exists(dir + "/run.db")) {
    if (auto db = store::RunDb::Open(dir + "/run.db", store::Mode::kReadOnly); db.ok()) {
      if (auto last = (*db)->LastIteration(); last.ok() && last->has_value()) start_iteration = (*last)->iteration;
    }
  }
  const int64_t target = options.iterations >= 0 ? start_iteration + options.iterations : cfg.ppo().max_iterations();

  // The learner's MPI ranks: mpirun from PATH (or $RGMT_MPIRUN) starts them.
  std::vector<std::string> mpirun;
  if (options.learner_ranks > 1) {
    if (!learner::LearnerRanks::Available()) {
      return fail(2, "--learner-ranks " + std::to_string(options.learner_ranks) +
                         ": this build has no MPI (install libopenmpi-dev and rebuild; deploy/install-deps.sh does)");
    }
    mpirun = learner::LocalMpirunCommand(options.learner_ranks);
    const std::string found = FindInPath(mpirun.front());
    if (found.empty()) return fail(2, "--learner-ranks: '" + mpirun.front() + "' is not on PATH (Debian: openmpi-bin)");
    mpirun.front() = found;
  }
  std::vector<Child> children;
  std::vector<pid_t> all_pids;  // every process started, restarts included (shm cleanup)
  pid_t pgid = 0;
  // `wrapper` (mpirun ...) runs the binary when given.
  auto start = [&](const std::string& name, const std::string& exe, std::vector<std::string> args, bool is_actor,
                   const std::string& log_name, const std::vector<std::string>& wrapper = {}) -> Status {
    Child c;
    c.name = name;
    c.is_actor = is_actor;
    c.log_path = dir + "/logs/" + log_name + ".log";
    args.insert(args.begin(), {"--config", cfg_path});
    std::string path = bin + "/" + exe;
    if (!wrapper.empty()) {
      args.insert(args.begin(), path);
      args.insert(args.begin(), wrapper.begin() + 1, wrapper.end());
      path = wrapper.front();
    }
    RGMT_ASSIGN_OR_RETURN(c.pid, Spawn(path, args, c.log_path, pgid));
    if (pgid == 0) pgid = c.pid;
    c.running = true;
    c.path = path;
    c.args = args;
    all_pids.push_back(c.pid);
    children.push_back(c);
    return OkStatus();
  };
  // Starts a dead child again with `args` (its own when empty).
  auto respawn = [&](Child& c, const std::vector<std::string>& args) -> Status {
    RGMT_ASSIGN_OR_RETURN(c.pid, Spawn(c.path, args.empty() ? c.args : args, c.log_path, pgid));
    c.running = true;
    c.restart_at = -1;
    ++c.restarts;
    all_pids.push_back(c.pid);
    return OkStatus();
  };
  auto signal_all = [&](int sig, bool actors_and_coordinator_only) {
    for (const Child& c : children) {
      if (c.running && (!actors_and_coordinator_only || c.name != "learner")) ::kill(c.pid, sig);
    }
  };
  auto reap = [&]() {
    std::vector<Child*> exited;
    for (Child& c : children) {
      if (!c.running) continue;
      int status = 0;
      if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.running = false;
        c.status = status;
        exited.push_back(&c);
      }
    }
    return exited;
  };
  auto any_running = [&]() {
    for (const Child& c : children) {
      if (c.running) return true;
    }
    return false;
  };
  auto any_pending = [&]() {
    for (const Child& c : children) {
      if (c.restart_at >= 0) return true;
    }
    return false;
  };
  auto cancel_restarts = [&]() {
    for (Child& c : children) c.restart_at = -1;
  };
  // Waits up to `seconds` for every child to exit; then `sig` to those left.
  auto wait_all = [&](double seconds, int sig) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
    while (any_running() && Clock::now() < deadline) {
      reap();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (any_running()) signal_all(sig, false);
  };

  Status started = start("coordinator", "rgmt-coordinator", {"--run-dir", dir}, false, "coordinator");
  std::vector<std::string> largs = {"--run-dir", dir, "--quiet"};
  if (options.iterations >= 0) largs.insert(largs.end(), {"--iterations", std::to_string(options.iterations)});
  if (!options.from_checkpoint.empty()) largs.insert(largs.end(), {"--from", options.from_checkpoint});
  if (options.resume) largs.push_back("--resume");
  if (options.inspect_update >= 0) largs.insert(largs.end(), {"--inspect-update", std::to_string(options.inspect_update)});
  if (started.ok()) started = start("learner", "rgmt-learner", largs, false, "learner", mpirun);
  // A restarted learner continues from its last checkpoint (or starts as the first did when
  // it had none) up to the run's target.
  std::vector<std::string> learner_restart;
  if (started.ok()) {
    learner_restart = children.back().args;
    std::vector<std::string> rest = {"--config", cfg_path, "--run-dir", dir, "--quiet", "--resume", "--until",
                                     std::to_string(target)};
    if (!options.from_checkpoint.empty()) rest.insert(rest.end(), {"--from", options.from_checkpoint});
    // The wrapper's own arguments (mpirun ...) stay; the learner's are replaced.
    const size_t own = learner_restart.size() - (largs.size() + 2);
    learner_restart.resize(own);
    learner_restart.insert(learner_restart.end(), rest.begin(), rest.end());
  }
  for (int a = 0; started.ok() && a < num_actors; ++a) {
    started = start("actor " + std::to_string(a), "rgmt-actor", {"--actor-id", std::to_string(a)}, true,
                    "actor_" + std::to_string(a));
  }
  if (!started.ok()) {
    signal_all(SIGTERM, false);
    wait_all(10, SIGKILL);
    wait_all(5, SIGKILL);
    return fail(1, started.message());
  }
  RGMT_LOG(INFO) << "started coordinator, learner"
                 << (options.learner_ranks > 1 ? " (" + std::to_string(options.learner_ranks) + " MPI ranks)" : "")
                 << " and " << num_actors << " actor(s) on bus topics " << bus::FullTopicName(bus::BusRunId(cfg.runtime(), cfg.run_id()), "*")
                 << BusDomainNote(cfg.runtime(), cfg.run_id()) << "; logs in " << dir << "/logs";

  std::unique_ptr<store::RunDb> db;
  int64_t shown_iteration = -1;
  std::string line;
  std::string last_eval;  // the latest from-frame-0 evaluation seen (eval.every_updates)
  auto refresh = [&](bool final) {
    if (!db && std::filesystem::exists(dir + "/run.db")) {
      if (auto d = store::RunDb::Open(dir + "/run.db", store::Mode::kReadOnly); d.ok()) db = std::move(*d);
    }
    if (!db) return;
    auto last = db->LastIteration();
    auto actors = db->ListActors();
    if (!last.ok() || !actors.ok()) return;
    int alive = 0;
    for (const store::ActorRow& a : *actors) alive += a.state == store::ActorState::kAlive;
    std::string l;
    if (last->has_value()) {
      const store::IterationRow& it = **last;
      result.last_iteration = it.iteration;
      auto opt = [](const std::optional<double>& v, const char* fmt) { return v ? Fmt(fmt, *v) : std::string("-"); };
      // clip_end: the share of training episodes that reached their clip's end from a sampled
      // start bin; eval: success from frame 0 (the paper's metric) at the last evaluation.
      if (it.generalist_success) {
        last_eval = " | eval " + Fmt("%.0f", 100.0 * *it.generalist_success) + " % @" + std::to_string(it.iteration);
      }
      l = "update " + std::to_string(it.iteration) + "/" + std::to_string(target) + " | " +
          opt(it.samples_per_s, "%.0f") + " samples/s | ep_len " + opt(it.mean_episode_length, "%.0f") +
          " | clip_end " + opt(it.success_rate, "%.2f") + last_eval + " | rho_bar " + opt(it.rho_bar, "%.3f") +
          " | lambda_con " + opt(it.lambda_con, "%.2f");
    } else {
      l = "starting";
    }
    l += " | actors " + std::to_string(alive) + "/" + std::to_string(num_actors) + " alive";
    if (result.restarts > 0) l += " | restarts " + std::to_string(result.restarts);
    const int64_t now_it = last->has_value() ? (**last).iteration : 0;
    if (options.progress && (l != line || final) && (now_it != shown_iteration || final || line.empty())) {
      options.progress(l, final);
      shown_iteration = now_it;
    }
    line = l;
  };

  bool stopping = false;
  bool failed = false;
  int64_t stall_iteration = -1;
  Clock::time_point stall_since = Clock::now();
  std::string first_failure;
  // When the coordinator ended cleanly while the learner still runs: a STOP the learner did
  // not send (another run with this run id on the bus), so nobody feeds the learner.
  double coordinator_gone_at = -1;
  auto learner_running = [&]() {
    for (const Child& c : children) {
      if (c.running && c.name == "learner") return true;
    }
    return false;
  };
  const config::RuntimeConfig& rt = cfg.runtime();
  // A dead child is started again unless the run is stopping, it failed on bad input (exit
  // 2) or it used up runtime.max_restarts; true when a restart was scheduled.
  auto schedule_restart = [&](Child& c) {
    // Exit 2 (bad input), 3 (a full disk) and 4 (no progress) would fail again.
    const int code = WIFEXITED(c.status) ? WEXITSTATUS(c.status) : -1;
    const bool final = code == 2 || code == 3 || code == 4;
    if (stopping || final || c.restarts >= rt.max_restarts()) return false;
    const double delay = std::min(60.0, rt.restart_backoff_s() * std::pow(2.0, c.restarts));
    c.restart_at = SteadyNow() + delay;
    RGMT_LOG(WARNING) << c.name << " died (" << Describe(c.status) << "); starting it again in " << Fmt("%.1f", delay)
                      << " s (restart " << c.restarts + 1 << " of " << rt.max_restarts() << "; runtime.max_restarts)"
                      << (c.name == "learner" ? " with --resume from its last checkpoint" : "") << "; see "
                      << c.log_path;
    return true;
  };
  auto note_failure = [&](const Child& c, bool with_tail) {
    failed = true;
    if (first_failure.empty()) {
      first_failure = "rgmt-" + c.name + " " + Describe(c.status) + "; " + c.log_path +
                      (with_tail ? ":\n" + Tail(c.log_path, 6) : std::string());
    }
  };
  while (any_running() || any_pending()) {
    const double now_s = SteadyNow();
    if (coordinator_gone_at >= 0 && !stopping && learner_running() &&
        now_s - coordinator_gone_at > rt.orphaned_learner_timeout_s()) {
      stopping = true;
      failed = true;
      cancel_restarts();
      first_failure = "the coordinator stopped " + Fmt("%.0f", rt.orphaned_learner_timeout_s()) +
                      " s ago but the learner did not end the run: a STOP on this run's control topic came from "
                      "elsewhere (another run with bus id '" + bus::BusRunId(rt, cfg.run_id()) +
                      "' on this bus: was runtime.run_nonce given to two runs?); stopped the learner";
      RGMT_LOG(ERROR) << first_failure;
      for (const Child& c : children) {
        if (c.running && c.name == "learner") ::kill(c.pid, SIGTERM);
      }
    }
    if (!stopping && options.stop != nullptr && options.stop->load()) {
      stopping = true;
      cancel_restarts();
      if (learner_running()) {
        RGMT_LOG(INFO) << "stopping: the learner checkpoints and ends the run";
        for (const Child& c : children) {
          if (c.running && c.name == "learner") ::kill(c.pid, SIGTERM);
        }
      } else {
        RGMT_LOG(INFO) << "stopping (the learner is down: its last checkpoint stands)";
        signal_all(SIGTERM, false);
      }
    }
    for (Child* c : reap()) {
      if (c->name == "learner") {
        if (Clean(c->status)) {
          // Done: the others follow its STOP; then they are told.
          stopping = true;
          cancel_restarts();
          wait_all(15, SIGTERM);
          wait_all(5, SIGKILL);
        } else if (!schedule_restart(*c)) {
          note_failure(*c, true);
          if (WIFEXITED(c->status) && WEXITSTATUS(c->status) == 2 && result.last_iteration == 0) result.exit_code = 2;
          if (WIFEXITED(c->status) && (WEXITSTATUS(c->status) == 3 || WEXITSTATUS(c->status) == 4)) {
            result.exit_code = WEXITSTATUS(c->status);
          }
          stopping = true;
          cancel_restarts();
          signal_all(SIGTERM, false);
          wait_all(15, SIGTERM);
          wait_all(5, SIGKILL);
        } else {
          ++result.restarts;
        }
      } else if (c->is_actor) {
        if (Clean(c->status)) continue;
        ++result.actors_died;
        if (schedule_restart(*c)) {
          ++result.restarts;
        } else if (!stopping) {
          note_failure(*c, false);
          RGMT_LOG(WARNING) << c->name << " died (" << Describe(c->status) << "); the run goes on without it; see "
                            << c->log_path;
        }
      } else if (Clean(c->status)) {
        if (learner_running()) coordinator_gone_at = SteadyNow();
      } else if (schedule_restart(*c)) {
        ++result.restarts;
      } else if (!stopping || !learner_running()) {
        // The coordinator exits cleanly after the learner's STOP (possibly a moment before the
        // learner itself is gone); any other end it cannot recover from stops the run.
        note_failure(*c, true);
        if (WIFEXITED(c->status) && WEXITSTATUS(c->status) == 2 && result.last_iteration == 0) result.exit_code = 2;
        stopping = true;
        cancel_restarts();
        signal_all(SIGTERM, false);
        wait_all(60, SIGKILL);
        wait_all(5, SIGKILL);
      }
    }
    // Pending restarts that are due.
    for (Child& c : children) {
      if (c.restart_at < 0 || SteadyNow() < c.restart_at || stopping) continue;
      const Status s = respawn(c, c.name == "learner" ? learner_restart : std::vector<std::string>{});
      if (!s.ok()) {
        c.restart_at = -1;
        note_failure(c, false);
        RGMT_LOG(ERROR) << "could not start " << c.name << " again: " << s.message();
        continue;
      }
      RGMT_LOG(INFO) << "started " << c.name << " again (pid " << c.pid << ", restart " << c.restarts << ")";
    }
    refresh(false);
    // No new update for runtime.stall_warning_s: say so (once per period), with who is alive.
    if (result.last_iteration != stall_iteration) {
      stall_iteration = result.last_iteration;
      stall_since = Clock::now();
    } else if (!stopping && std::chrono::duration<double>(Clock::now() - stall_since).count() >
                                cfg.runtime().stall_warning_s()) {
      stall_since = Clock::now();
      RGMT_LOG(WARNING) << "no new update for " << Fmt("%.0f", cfg.runtime().stall_warning_s()) << " s (at update "
                        << result.last_iteration << "; " << line << "); see " << dir << "/logs/learner.log";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  refresh(true);

  // Shared-memory files our children left (a killed child leaves its segments behind).
  bus::ShmCleanupOptions so;
  so.only_pids = all_pids;
  so.min_age_s = 0;
  if (auto r = bus::RemoveLeftoverShmFiles(so); r.ok() && !r->removed.empty()) {
    RGMT_LOG(INFO) << "removed " << r->removed.size() << " shared-memory files of this run's processes";
  }
  bus::ShmCleanupOptions segs;
  segs.name_prefix = "fastrtps_";
  (void)bus::RemoveLeftoverShmFiles(segs);

  if (failed) {
    if (result.exit_code == 0) result.exit_code = 1;
    result.message = first_failure;
  }
  return result;
}

}  // namespace rgmt::deploy
