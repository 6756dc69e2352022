// The child processes of one run on one machine, and their restart policy: what `rgmt
// train` (deploy/launch/launcher.h) and a cluster node build on. A Supervisor owns no run logic:
// it starts children in one process group, reaps them without blocking, signals them, and
// starts a dead one again when its RestartPolicy allows. Not thread-safe.
#ifndef RGMT_DEPLOY_LAUNCH_SUPERVISOR_H_
#define RGMT_DEPLOY_LAUNCH_SUPERVISOR_H_

#include <sys/types.h>

#include <deque>
#include <functional>
#include <string>
#include <vector>

#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::deploy {

// When a dead child is started again: after backoff_s x 2^k (at most max_delay_s) for its
// k-th restart, up to max_restarts times, unless it exited with one of final_exit_codes.
struct RestartPolicy {
  int max_restarts = 0;
  double backoff_s = 1.0;
  double max_delay_s = 60.0;
  // 2 (bad input), 3 (a full disk) and 4 (no progress) would fail again.
  std::vector<int> final_exit_codes = {2, 3, 4};

  // runtime.supervision.max_restarts and runtime.supervision.restart_backoff_s.
  static RestartPolicy FromConfig(const config::RuntimeConfig& runtime);
  // The wait before restart number restarts + 1.
  double Delay(int restarts) const;
  // True when a waitpid status is an exit with a final code.
  bool IsFinal(int status) const;
};

// kDiscovery: a Fast DDS Discovery Server a cluster head runs for the others.
enum class ChildRole { kCoordinator, kLearner, kActor, kDiscovery };

struct ChildSpec {
  std::string name;  // "learner", "coordinator", "actor 3": in logs and messages
  ChildRole role = ChildRole::kActor;
  std::string path;  // the executable
  std::vector<std::string> args;
  // The arguments of a restart; empty: args again.
  std::vector<std::string> restart_args;
  std::string restart_note;  // how a restart differs, for the log ("with --resume ...")
  std::string log_path;      // stdout and stderr are appended here
};

struct Child {
  ChildSpec spec;
  pid_t pid = -1;
  bool running = false;
  int status = 0;          // the waitpid status once exited
  int restarts = 0;        // times started again after dying
  double restart_at = -1;  // steady-clock seconds of a pending restart, or -1
};

// "exit 3", "killed by Killed".
std::string DescribeStatus(int status);
// True for a normal exit with code 0.
bool ExitedCleanly(int status);
// The exit code of a normal exit, else -1.
int ExitCodeOf(int status);
// The last n lines of a text file ("" when unreadable), for error messages.
std::string TailOfFile(const std::string& path, int n);
// `name` if it has a '/', else the first executable `name` on $PATH; "" if none.
std::string FindInPath(const std::string& name);
// Seconds on the steady clock.
double SteadySeconds();

class Supervisor {
 public:
  explicit Supervisor(RestartPolicy policy) : policy_(std::move(policy)) {}

  // fork + exec with stdout / stderr appended to spec.log_path, stdin from /dev/null, in the
  // supervisor's process group (the first child leads it), SIGTERM when this process dies.
  Status Start(ChildSpec spec);
  // The children that exited since the last call (their status is set).
  std::vector<Child*> Reap();
  bool AnyRunning() const;
  bool AnyPendingRestart() const;
  bool Running(ChildRole role) const;
  // Sends sig to every running child for which `which` is true (all when null).
  void Signal(int sig, const std::function<bool(const Child&)>& which = nullptr);
  void Signal(int sig, ChildRole role);
  // Waits up to `seconds` for every child for which `which` is true (all when null) to exit,
  // reaping all; then sends `sig` to those of them left.
  void WaitAll(double seconds, int sig, const std::function<bool(const Child&)>& which = nullptr);
  // Asks for the child to be started again by the policy; false when it may not be (a final
  // exit code, or max_restarts used). Logs the decision.
  bool ScheduleRestart(Child& child);
  void CancelRestarts();
  // Starts the restarts that are due. `on_failure` gets each child that could not be started
  // (its restart is dropped).
  void StartDueRestarts(const std::function<void(Child&, const Status&)>& on_failure);
  // Removes the shared-memory files every child ever started left behind (restarts
  // included); returns how many.
  size_t RemoveLeftoverShm() const;

  // Stable addresses: a Start does not move the children before it.
  const std::deque<Child>& children() const { return children_; }

 private:
  Status Spawn(Child& child, const std::vector<std::string>& args);

  RestartPolicy policy_;
  std::deque<Child> children_;
  std::vector<pid_t> all_pids_;  // every process started, restarts included
  pid_t pgid_ = 0;
};

}  // namespace rgmt::deploy

#endif  // RGMT_DEPLOY_LAUNCH_SUPERVISOR_H_
