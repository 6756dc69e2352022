#include "deploy/launch/supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "common/bus/shm_cleanup.h"
#include "common/util/files.h"
#include "common/util/log.h"

namespace rgmt::deploy {
namespace {

std::string Seconds(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

}  // namespace

RestartPolicy RestartPolicy::FromConfig(const config::RuntimeConfig& runtime) {
  RestartPolicy p;
  p.max_restarts = runtime.supervision().max_restarts();
  p.backoff_s = runtime.supervision().restart_backoff_s();
  return p;
}

double RestartPolicy::Delay(int restarts) const {
  return std::min(max_delay_s, backoff_s * std::pow(2.0, restarts));
}

bool RestartPolicy::IsFinal(int status) const {
  const int code = ExitCodeOf(status);
  return code >= 0 && std::find(final_exit_codes.begin(), final_exit_codes.end(), code) !=
                          final_exit_codes.end();
}

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

bool ExitedCleanly(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

int ExitCodeOf(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }

std::string TailOfFile(const std::string& path, int n) {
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

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Status Supervisor::Spawn(Child& child, const std::vector<std::string>& args) {
  std::vector<std::string> all = {child.spec.path};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string& log_path = child.spec.log_path;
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
    ::setpgid(0, pgid_);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(1);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::setpgid(pid, pgid_ == 0 ? pid : pgid_);
  ::close(log_fd);
  if (null_fd >= 0) ::close(null_fd);
  if (pgid_ == 0) pgid_ = pid;
  child.pid = pid;
  child.running = true;
  child.restart_at = -1;
  all_pids_.push_back(pid);
  return OkStatus();
}

Status Supervisor::Start(ChildSpec spec) {
  Child c;
  c.spec = std::move(spec);
  RGMT_RETURN_IF_ERROR(Spawn(c, c.spec.args));
  children_.push_back(std::move(c));
  return OkStatus();
}

std::vector<Child*> Supervisor::Reap() {
  std::vector<Child*> exited;
  for (Child& c : children_) {
    if (!c.running) continue;
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.running = false;
      c.status = status;
      exited.push_back(&c);
    }
  }
  return exited;
}

bool Supervisor::AnyRunning() const {
  return std::any_of(children_.begin(), children_.end(), [](const Child& c) { return c.running; });
}

bool Supervisor::AnyPendingRestart() const {
  return std::any_of(children_.begin(), children_.end(),
                     [](const Child& c) { return c.restart_at >= 0; });
}

bool Supervisor::Running(ChildRole role) const {
  return std::any_of(children_.begin(), children_.end(),
                     [role](const Child& c) { return c.running && c.spec.role == role; });
}

void Supervisor::Signal(int sig, const std::function<bool(const Child&)>& which) {
  for (const Child& c : children_) {
    if (c.running && (!which || which(c))) ::kill(c.pid, sig);
  }
}

void Supervisor::Signal(int sig, ChildRole role) {
  Signal(sig, [role](const Child& c) { return c.spec.role == role; });
}

void Supervisor::WaitAll(double seconds, int sig, const std::function<bool(const Child&)>& which) {
  auto any = [&] {
    return std::any_of(children_.begin(), children_.end(),
                       [&](const Child& c) { return c.running && (!which || which(c)); });
  };
  const double deadline = SteadySeconds() + seconds;
  while (any() && SteadySeconds() < deadline) {
    Reap();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (any()) Signal(sig, which);
}

bool Supervisor::ScheduleRestart(Child& c) {
  if (policy_.IsFinal(c.status) || c.restarts >= policy_.max_restarts) return false;
  const double delay = policy_.Delay(c.restarts);
  c.restart_at = SteadySeconds() + delay;
  RGMT_LOG(WARNING) << c.spec.name << " died (" << DescribeStatus(c.status)
                    << "); starting it again in " << Seconds(delay) << " s (restart "
                    << c.restarts + 1 << " of " << policy_.max_restarts
                    << "; runtime.supervision.max_restarts)"
                    << (c.spec.restart_note.empty() ? "" : " " + c.spec.restart_note) << "; see "
                    << c.spec.log_path;
  return true;
}

void Supervisor::CancelRestarts() {
  for (Child& c : children_) c.restart_at = -1;
}

void Supervisor::StartDueRestarts(const std::function<void(Child&, const Status&)>& on_failure) {
  for (Child& c : children_) {
    if (c.restart_at < 0 || SteadySeconds() < c.restart_at) continue;
    const Status s = Spawn(c, c.spec.restart_args.empty() ? c.spec.args : c.spec.restart_args);
    if (!s.ok()) {
      c.restart_at = -1;
      RGMT_LOG(ERROR) << "could not start " << c.spec.name << " again: " << s.message();
      if (on_failure) on_failure(c, s);
      continue;
    }
    ++c.restarts;
    RGMT_LOG(INFO) << "started " << c.spec.name << " again (pid " << c.pid << ", restart "
                   << c.restarts << ")";
  }
}

size_t Supervisor::RemoveLeftoverShm() const {
  bus::ShmCleanupOptions mine;
  mine.only_pids = all_pids_;
  mine.min_age_s = 0;
  size_t removed = 0;
  if (auto r = bus::RemoveLeftoverShmFiles(mine); r.ok()) removed = r->removed.size();
  // Fast DDS's own segments, which carry no pid: those no live process holds.
  bus::ShmCleanupOptions segments;
  segments.name_prefix = "fastrtps_";
  (void)bus::RemoveLeftoverShmFiles(segments);
  return removed;
}

}  // namespace rgmt::deploy
