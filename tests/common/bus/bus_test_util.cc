#include "tests/common/bus/bus_test_util.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

namespace rgmt::bus::testing {

namespace {
uint8_t PatternByte(uint64_t seq, size_t i) {
  return static_cast<uint8_t>((seq * 131 + i * 7 + (i >> 12)) & 0xff);
}
double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

std::string PatternMessage(uint64_t seq, size_t size) {
  std::string m(size < 8 ? 8 : size, '\0');
  for (int b = 0; b < 8; ++b) m[b] = static_cast<char>((seq >> (8 * b)) & 0xff);
  for (size_t i = 8; i < m.size(); ++i) m[i] = static_cast<char>(PatternByte(seq, i));
  return m;
}

bool CheckPattern(const std::string& message, uint64_t* seq) {
  if (message.size() < 8) return false;
  uint64_t s = 0;
  for (int b = 0; b < 8; ++b) s |= uint64_t{static_cast<uint8_t>(message[b])} << (8 * b);
  for (size_t i = 8; i < message.size(); ++i) {
    if (static_cast<uint8_t>(message[i]) != PatternByte(s, i)) return false;
  }
  *seq = s;
  return true;
}

int TestDomainId() {
  if (const char* env = std::getenv("RGMT_TEST_DDS_DOMAIN"); env && *env) return std::atoi(env);
  static const int domain = [] {
    const std::string dir = "/tmp/rgmt-test-domains";
    ::mkdir(dir.c_str(), 01777);  // shared by users: sticky, like /tmp
    const int first = static_cast<int>(::getpid() % 100);
    for (int i = 0; i < 100; ++i) {
      const int d = 100 + (first + i) % 100;
      const std::string path = dir + "/" + std::to_string(d) + ".lock";
      const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return d;  // fd stays open: the lock lives with us
      ::close(fd);
    }
    std::fprintf(stderr,
                 "TestDomainId: no free domain in 100..199 under %s; using 100 + pid %% 100\n",
                 dir.c_str());
    return 100 + first;
  }();
  return domain;
}

std::string UniqueRunId(const std::string& base) {
  static std::atomic<int> counter{0};
  return base + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

int FreeUdpPort() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  ::close(fd);
  return port;
}

ChildProcess::~ChildProcess() {
  Kill();
  if (out_fd_ >= 0) ::close(out_fd_);
}

bool ChildProcess::Start(const std::vector<std::string>& argv, const std::string& stderr_path) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return false;
  int err_fd = -1;
  if (!stderr_path.empty()) {
    err_fd = ::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (err_fd < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      return false;
    }
  }
  const pid_t parent = ::getpid();
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    if (err_fd >= 0) ::close(err_fd);
    return false;
  }
  if (pid == 0) {
    // child: own group (so Kill takes its children too), dies with the test
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(fds[1], STDOUT_FILENO);
    if (err_fd >= 0) ::dup2(err_fd, STDERR_FILENO);
    ::execv(args[0], args.data());
    std::fprintf(stderr, "exec %s: %s\n", args[0], std::strerror(errno));
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from here: no race with the child's own call
  ::close(fds[1]);
  if (err_fd >= 0) ::close(err_fd);
  pid_ = pid;
  out_fd_ = fds[0];
  return true;
}

std::optional<std::string> ChildProcess::ReadLine(double timeout_s) {
  const double deadline = Now() + timeout_s;
  for (;;) {
    const size_t nl = buffer_.find('\n');
    if (nl != std::string::npos) {
      std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      return line;
    }
    if (out_fd_ < 0) return std::nullopt;
    const double left = deadline - Now();
    if (left <= 0) return std::nullopt;
    pollfd p{out_fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left * 1000) + 1);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    char chunk[4096];
    const ssize_t n = ::read(out_fd_, chunk, sizeof(chunk));
    if (n <= 0) {
      ::close(out_fd_);
      out_fd_ = -1;
      continue;
    }
    buffer_.append(chunk, static_cast<size_t>(n));
  }
}

std::optional<std::string> ChildProcess::WaitForLine(const std::string& prefix, double timeout_s) {
  const double deadline = Now() + timeout_s;
  for (;;) {
    std::optional<std::string> line = ReadLine(deadline - Now());
    if (!line) return std::nullopt;
    if (line->compare(0, prefix.size(), prefix) == 0) return line;
  }
}

void ChildProcess::Kill() {
  if (pid_ <= 0 || reaped_) return;
  ::kill(-pid_, SIGKILL);
  ::kill(pid_, SIGKILL);
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  reaped_ = true;
}

int ChildProcess::Wait(double timeout_s) {
  if (pid_ <= 0 || reaped_) return -1;
  const double deadline = Now() + timeout_s;
  for (;;) {
    // look without reaping: while the child is a zombie its group id cannot be reused
    siginfo_t info{};
    if (::waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
        info.si_pid == pid_) {
      ::kill(-pid_, SIGKILL);  // anything it left in its group
      int status = 0;
      while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
      }
      reaped_ = true;
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    }
    if (Now() >= deadline) {
      Kill();
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace rgmt::bus::testing
