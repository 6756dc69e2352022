// Removal of the shared-memory files Fast DDS leaves behind a killed process
// (/dev/shm/fastrtps_* segments, ports and their locks, sem.fastrtps_* port mutexes, and
// fast_datasharing_* pools, which `fastdds shm clean` misses: upstream issue #5308). Used by
// the launcher and by the bus tests.
//
// Files go in groups: a segment or port "fastrtps_X" with its lock files "fastrtps_X_el" /
// "fastrtps_X_sl" and its port mutex "sem.fastrtps_X_mutex"; each data-sharing pool
// "fast_datasharing_..." alone. A group is removed, whole, only when ALL of these hold:
//  - no live process we can inspect has any member open or mapped (/proc/<pid>/fd, maps);
//  - no member lock file is locked (flock, as `fastdds shm clean` tests: Fast DDS holds
//    them while the owner lives);
//  - every member is a regular file of this user, older than `min_age_s` (a process may be
//    between creating and mapping it);
//  - for a data-sharing pool, which carries its creator's pid (Fast DDS 2.9 puts the low 16
//    bits in bytes 4-5 of the participant GUID prefix): no live process has a pid with those
//    low 16 bits;
//  - for a group with neither lock files nor a pid: every live process's open files could be
//    read (a process whose maps alone are unreadable still shows its open files).
#ifndef RGMT_COMMON_BUS_SHM_CLEANUP_H_
#define RGMT_COMMON_BUS_SHM_CLEANUP_H_

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/util/status.h"

namespace rgmt::bus {

struct ShmCleanupOptions {
  std::string dir = "/dev/shm";  // where Fast DDS keeps its files on Linux
  double min_age_s = 2.0;        // files changed more recently are kept
  // If non-empty: only data-sharing pools whose creator pid (low 16 bits) matches one of
  // these (a launcher's dead children, a test's killed helpers); other groups are kept.
  std::vector<pid_t> only_pids;
  std::string name_prefix;  // if non-empty: only groups whose base name starts with it
  bool dry_run = false;     // report what would be removed, remove nothing
};

struct ShmCleanupReport {
  std::vector<std::string> removed;    // file names (without dir), or would be with dry_run
  int in_use = 0;                      // files kept: their group is open, mapped or locked
  int kept = 0;                        // files kept for another rule (age, pid, owner, filter)
  int uninspectable_processes = 0;     // live processes whose open files could not be read
  int partly_inspected_processes = 0;  // live processes whose maps (only) could not be read
};

// Removes leftover Fast DDS shared-memory files under the rules above. kNotFound if `dir`
// does not exist; files that vanish meanwhile are ignored.
StatusOr<ShmCleanupReport> RemoveLeftoverShmFiles(const ShmCleanupOptions& options);

// The low 16 bits of the creator pid of a Fast DDS shared-memory file, when its name carries
// them: "fast_datasharing_01.0f.HH.HH.PP.PP.RR.RR.00.00.00.00_0.0.1.3" (GUID prefix: vendor,
// host, pid low byte first, random, participant id; then the writer's entity id); nullopt
// for other names.
std::optional<uint16_t> ShmFileCreatorPid16(const std::string& file_name);

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_SHM_CLEANUP_H_
