// Helpers of the bus tests and of their helper process (bus_test_peer): patterned messages,
// a per-process DDS domain id, and a child process that cannot outlive its test.
#ifndef RGMT_TESTS_COMMON_BUS_BUS_TEST_UTIL_H_
#define RGMT_TESTS_COMMON_BUS_BUS_TEST_UTIL_H_

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace rgmt::bus::testing {

// A message of `size` (>= 8) bytes: `seq` little-endian, then bytes depending on seq and index.
std::string PatternMessage(uint64_t seq, size_t size);
// True if `message` is PatternMessage(seq, message.size()); sets *seq.
bool CheckPattern(const std::string& message, uint64_t* seq);

// A DDS domain id (100..199) that no other live test process has: the first, from
// 100 + pid % 100 on, whose lock file (/tmp/rgmt-test-domains/D.lock) this process can lock;
// held until it exits, and the same for every call. $RGMT_TEST_DDS_DOMAIN overrides it.
// (Tests of two processes on one domain see each other's discovery traffic: a short-lived
// participant of one, or a kill, reached the other's SHM ports.)
int TestDomainId();
// "<base>-<pid>-<n>": a run id no other test or process uses.
std::string UniqueRunId(const std::string& base);
// A UDP port on 127.0.0.1 that was free a moment ago.
int FreeUdpPort();

// A child process (fork + exec) in its own process group, with its stdout on a pipe. It is
// SIGKILLed with its group when this object dies, and by the kernel if the test dies.
class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Starts argv[0] (a path) with `argv`; false (and a message on stderr) if it did not start.
  // The child's stderr is this process's, or the file `stderr_path` (truncated) when given.
  bool Start(const std::vector<std::string>& argv, const std::string& stderr_path = "");
  // The next line of the child's stdout, waiting up to `timeout_s`; nullopt on timeout/EOF.
  std::optional<std::string> ReadLine(double timeout_s);
  // Reads lines until one starts with `prefix`; returns it, or nullopt on timeout/EOF.
  std::optional<std::string> WaitForLine(const std::string& prefix, double timeout_s);
  // SIGKILLs the child's process group and reaps the child.
  void Kill();
  // Waits up to `timeout_s` for the child to exit; its exit code, or -1 (then kills it).
  int Wait(double timeout_s);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::string buffer_;
  bool reaped_ = false;
};

}  // namespace rgmt::bus::testing

#endif  // RGMT_TESTS_COMMON_BUS_BUS_TEST_UTIL_H_
