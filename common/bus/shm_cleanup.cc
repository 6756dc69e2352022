#include "common/bus/shm_cleanup.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <string_view>

namespace rgmt::bus {

namespace {

constexpr std::string_view kDataSharingPrefix = "fast_datasharing_";
constexpr std::string_view kShmPrefix = "fastrtps_";
constexpr std::string_view kSemPrefix = "sem.fastrtps_";

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

bool IsLockFile(std::string_view name) {
  return StartsWith(name, kShmPrefix) && (EndsWith(name, "_el") || EndsWith(name, "_sl"));
}

// The group a Fast DDS file belongs to, or "" if it is not one of Fast DDS's.
std::string GroupOf(std::string_view name) {
  if (StartsWith(name, kDataSharingPrefix)) return std::string(name);
  if (StartsWith(name, kSemPrefix) && EndsWith(name, "_mutex")) {
    return std::string(name.substr(4, name.size() - 4 - 6));  // sem.<base>_mutex
  }
  if (!StartsWith(name, kShmPrefix)) return "";
  if (IsLockFile(name)) return std::string(name.substr(0, name.size() - 3));
  return std::string(name);
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool IsAllDigits(const char* s) {
  if (*s == '\0') return false;
  for (; *s; ++s) {
    if (*s < '0' || *s > '9') return false;
  }
  return true;
}

// What a /proc scan found.
struct ProcScan {
  std::set<std::string> in_use;  // names under the folder some live process has open or mapped
  std::set<uint16_t> live_pid16;
  int uninspectable = 0;
  int partly_inspected = 0;
};

// Adds the file name of `path` to `in_use` when `path` is directly under `dir_slash`.
void NoteUse(const std::string& path, const std::string& dir_slash, std::set<std::string>* in_use) {
  if (path.size() <= dir_slash.size() || path.compare(0, dir_slash.size(), dir_slash) != 0) return;
  std::string name = path.substr(dir_slash.size());
  const std::string deleted = " (deleted)";
  if (EndsWith(name, deleted)) name.resize(name.size() - deleted.size());
  if (name.find('/') == std::string::npos) in_use->insert(name);
}

// True if the process still exists and is not a zombie (a zombie holds no files).
bool IsLiveNonZombie(const std::string& pid_dir) {
  std::ifstream stat_file(pid_dir + "/stat");
  std::string stat_line;
  if (!std::getline(stat_file, stat_line)) return false;  // exited
  const size_t paren = stat_line.rfind(')');              // "pid (comm) S ..."
  if (paren == std::string::npos || paren + 2 >= stat_line.size()) return true;
  const char state = stat_line[paren + 2];
  return state != 'Z' && state != 'X';
}

// Scans one process's open files and maps.
void ScanProcess(const std::string& pid_dir, const std::string& dir_slash, ProcScan* scan) {
  const std::string fd_dir = pid_dir + "/fd";
  DIR* fds = ::opendir(fd_dir.c_str());
  if (fds == nullptr) {
    if (IsLiveNonZombie(pid_dir)) ++scan->uninspectable;
    return;
  }
  while (dirent* e = ::readdir(fds)) {
    if (e->d_name[0] == '.') continue;
    char target[4096];
    const std::string link = fd_dir + "/" + e->d_name;
    const ssize_t n = ::readlink(link.c_str(), target, sizeof(target) - 1);
    if (n <= 0) continue;
    NoteUse(std::string(target, static_cast<size_t>(n)), dir_slash, &scan->in_use);
  }
  ::closedir(fds);
  std::ifstream maps(pid_dir + "/maps");
  std::string line;
  bool read_any = false;
  while (std::getline(maps, line)) {
    read_any = true;
    const size_t slash = line.find('/');
    if (slash != std::string::npos) NoteUse(line.substr(slash), dir_slash, &scan->in_use);
  }
  // a live user process always has mappings; none readable means we were refused
  if (!read_any && IsLiveNonZombie(pid_dir)) ++scan->partly_inspected;
}

ProcScan ScanProcesses(const std::string& dir_slash) {
  ProcScan scan;
  DIR* proc = ::opendir("/proc");
  if (proc == nullptr) {
    scan.uninspectable = 1;  // no /proc: trust nothing without a lock or a pid
    return scan;
  }
  while (dirent* e = ::readdir(proc)) {
    if (!IsAllDigits(e->d_name)) continue;
    const long pid = std::strtol(e->d_name, nullptr, 10);
    scan.live_pid16.insert(static_cast<uint16_t>(pid & 0xffff));
    ScanProcess(std::string("/proc/") + e->d_name, dir_slash, &scan);
  }
  ::closedir(proc);
  return scan;
}

// True if some process holds a flock on `path` (Fast DDS's liveness locks).
bool IsLocked(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool locked = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // releases the lock if we got it
  return locked;
}

}  // namespace

std::optional<uint16_t> ShmFileCreatorPid16(const std::string& file_name) {
  if (!StartsWith(file_name, kDataSharingPrefix)) return std::nullopt;
  // 12 GUID prefix octets "xx." ... "xx", then "_"
  const std::string_view guid = std::string_view(file_name).substr(kDataSharingPrefix.size());
  if (guid.size() < 12 * 3) return std::nullopt;
  int octet[12];
  for (int i = 0; i < 12; ++i) {
    const int hi = HexDigit(guid[3 * i]);
    const int lo = HexDigit(guid[3 * i + 1]);
    const char sep = guid[3 * i + 2];
    if (hi < 0 || lo < 0 || sep != (i < 11 ? '.' : '_')) return std::nullopt;
    octet[i] = hi * 16 + lo;
  }
  if (octet[0] != 0x01 || octet[1] != 0x0f) return std::nullopt;  // eProsima's vendor id
  return static_cast<uint16_t>(octet[4] | (octet[5] << 8));
}

StatusOr<ShmCleanupReport> RemoveLeftoverShmFiles(const ShmCleanupOptions& options) {
  std::string dir = options.dir;
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) {
    return NotFoundError("shm cleanup: cannot open '" + dir + "': " + std::strerror(errno));
  }
  std::map<std::string, std::vector<std::string>> groups;  // base -> member file names
  while (dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    const std::string group = GroupOf(name);
    if (!group.empty()) groups[group].push_back(name);
  }
  ::closedir(d);

  ShmCleanupReport report;
  if (groups.empty()) return report;
  const ProcScan scan = ScanProcesses(dir + "/");
  report.uninspectable_processes = scan.uninspectable;
  report.partly_inspected_processes = scan.partly_inspected;
  std::set<uint16_t> wanted_pid16;
  for (pid_t pid : options.only_pids) wanted_pid16.insert(static_cast<uint16_t>(pid & 0xffff));
  const time_t now = ::time(nullptr);
  const uid_t me = ::geteuid();

  for (const auto& [base, members] : groups) {
    const int n = static_cast<int>(members.size());
    bool in_use = false;
    bool has_lock = false;
    bool removable = StartsWith(base, options.name_prefix);
    for (const std::string& name : members) {
      const std::string path = dir + "/" + name;
      if (scan.in_use.count(name) > 0) in_use = true;
      if (IsLockFile(name)) {
        has_lock = true;
        if (!in_use && IsLocked(path)) in_use = true;
      }
      struct stat st;
      if (::lstat(path.c_str(), &st) != 0) continue;  // vanished
      const time_t changed = st.st_mtime > st.st_ctime ? st.st_mtime : st.st_ctime;
      removable = removable && S_ISREG(st.st_mode) && st.st_uid == me &&
                  std::difftime(now, changed) >= options.min_age_s;
    }
    if (in_use) {
      report.in_use += n;
      continue;
    }
    const std::optional<uint16_t> pid16 = ShmFileCreatorPid16(base);
    if (pid16) {
      removable = removable && scan.live_pid16.count(*pid16) == 0 &&
                  (wanted_pid16.empty() || wanted_pid16.count(*pid16) > 0);
    } else {
      removable = removable && wanted_pid16.empty() && (has_lock || scan.uninspectable == 0);
    }
    if (!removable) {
      report.kept += n;
      continue;
    }
    for (const std::string& name : members) {
      const std::string path = dir + "/" + name;
      if (!options.dry_run && ::unlink(path.c_str()) != 0 && errno != ENOENT) {
        ++report.kept;
        continue;
      }
      report.removed.push_back(name);
    }
  }
  return report;
}

}  // namespace rgmt::bus
