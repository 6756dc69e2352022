// Every workaround rgmt carries for a defect of Fast DDS 2.9.1 (Debian 12's), each naming the
// upstream issue or the measurement that found it. Remove one when the library it works
// around is fixed (the upstream version is named). Includes no Fast DDS header: the
// launcher picks a run's domain with DomainOfThisUser.
#ifndef RGMT_COMMON_BUS_FASTDDS_WORKAROUNDS_H_
#define RGMT_COMMON_BUS_FASTDDS_WORKAROUNDS_H_

#include <sys/types.h>
#include <unistd.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/util/status.h"

namespace rgmt::bus {

// Not in this module, as it needs the run protocol: a participant that was silent for longer
// than its lease (SIGSTOP) may, once it speaks again, not be matched again by a peer that
// dropped it. Seen once (2026-12-25, the full suite under load) in RuntimeTest.ARunWithout
// UpdatesIsReportedAndGoesOnWhenItsActorThaws: the coordinator heard the thawed actor again,
// the learner heard nothing of it, old writers or new, for 2 minutes. The actor then exits to
// rejoin as a new participant (ActorService, RejoinAfterAFreeze). Upstream: unconfirmed which
// release fixes it; check with that test after an upgrade.

// RTPS well-known ports: PB 7400 + DG 250 per domain; then d1 10 (metatraffic unicast) and
// d3 11 (user unicast) + PG 2 per participant id. SHM names its port files after them.
int DomainPortBase(int domain_id);
// (DG - d1) / PG: beyond, a participant's ports run into the next domain's.
inline constexpr int kMaxShmParticipantIds = 120;

// The lowest participant id of `domain_id` whose SHM port files are not in `shm_dir`, or -1.
// Fast DDS 2.9.1 lacks the 2.9.2 fix for stale SHM ports (eProsima/Fast-DDS#3642): a
// participant that takes over the id (so the port numbers) of a SIGKILLed one is never
// reached by the live participants that still map the dead one's port. Its files stay while
// they are mapped (the cleanup keeps them), so an id without files is one nobody remembers.
// A race with a participant starting at the same moment is harmless: Fast DDS moves an
// explicit id's ports on when they are taken.
// Ids given to MarkShmParticipantIdUnusable are skipped too.
int FreshShmParticipantId(int domain_id, const std::string& shm_dir);

// The shared lock of a domain's SHM discovery port, held by every rgmt SHM participant while
// it lives. Fast DDS 2.9.1 takes the lock (SHM_DIR/fastrtps_port<7400 + 250 * domain>_sl)
// only in the participant that created the port, and a participant that opens the port when
// the lock is free takes it for a zombie and deletes it. So after a SIGKILL of the creator,
// the next participant to start deleted the port the live ones still listened on and made a
// new one: it was not heard until the others reset the port too, and never if they did not
// (measured: "Port 23650 Zombie. Reset the port" with two live participants; the cause of a
// flaky restart test). Held by all, the lock is free exactly when no participant is left.
class ShmDiscoveryLock {
 public:
  // The lock of `domain_id` in `shm_dir`, or an error naming the file (the participant then
  // starts without it, as with Fast DDS alone).
  static StatusOr<std::unique_ptr<ShmDiscoveryLock>> Acquire(int domain_id,
                                                             const std::string& shm_dir);
  // Unlocks; removes the file if no one else holds it (as Fast DDS does for its own lock).
  ~ShmDiscoveryLock();
  ShmDiscoveryLock(const ShmDiscoveryLock&) = delete;
  ShmDiscoveryLock& operator=(const ShmDiscoveryLock&) = delete;
  const std::string& path() const { return path_; }

 private:
  ShmDiscoveryLock(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_;
  std::string path_;
};

// SHM_DIR/fastrtps_port<7400 + 250 * domain_id>_sl.
std::string ShmDiscoveryLockPath(int domain_id, const std::string& shm_dir);

// Makes FreshShmParticipantId skip `id` for the rest of this process (a participant that
// failed to start on it; Fast DDS keeps it registered). Negative ids are ignored.
void MarkShmParticipantIdUnusable(int id);

// Fast DDS's host id, as its SHM locators carry it (bytes 1-2 of the address; Fast DDS 2.9.1
// src/cpp/utils/Host.hpp, not installed).
uint16_t FastDdsHostId();

// The metatraffic unicast ports of the live SHM participants of this host in `domain_id`,
// but `own_id`'s (the unicast discovery peers of a participant; see dds_qos.cc).
std::vector<uint32_t> ShmMetatrafficPeers(int domain_id, int own_id, const std::string& shm_dir);

// A shared-memory file of `domain_id` (its port range) that another user owns.
struct ShmOwner {
  uid_t uid = 0;
  std::string user;  // the name, or "uid N"
  std::string file;
};
// Fast DDS 2.9.1 creates its SHM ports, their locks and mutexes for their creator alone
// (0644; unrestricted permissions came with 2.10, eProsima/Fast-DDS#3557, and #3535 reports
// nodes that cannot talk after another user ran): a participant of another user maps them
// but cannot write, and discovers nothing, without an error. The first such file in
// `shm_dir`, or nullopt when the domain is this user's to take.
std::optional<ShmOwner> ForeignShmOwner(int domain_id, const std::string& shm_dir, uid_t uid);
// `preferred` (in 1..99), or the next domain in 1..99 (wrapping) that no other user's SHM
// files hold; `preferred` when all are held.
int DomainOfThisUser(int preferred, const std::string& shm_dir, uid_t uid);

// Measured on 2.9.1 (see the .cc): intraprocess delivery stalls a keep-all stream. Turns it
// off for the whole process.
void DisableIntraprocessDelivery();

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_FASTDDS_WORKAROUNDS_H_
