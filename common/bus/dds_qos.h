// The Fast DDS QoS of DdsBus, in one place: the participant (transports, discovery, lease)
// and the writer / reader of each QosKind. DdsBus builds its entities from these; the bus
// benchmark builds its bare-Fast-DDS baseline from the very same values.
//
// This header includes Fast DDS: only common/bus and the bus benchmark include it.
#ifndef RGMT_COMMON_BUS_DDS_QOS_H_
#define RGMT_COMMON_BUS_DDS_QOS_H_

#include <fastdds/rtps/attributes/ServerAttributes.h>

#include <cstdint>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <memory>
#include <string>

#include "common/bus/bus.h"
#include "common/bus/dds_bus.h"
#include "common/util/status.h"

namespace rgmt::bus {

// SHM max_message_size: the biggest message plus RTPS headers, capped at half the segment
// (a larger sample is fragmented into pieces of that size; it still arrives).
uint32_t ShmMaxMessageSize(const DdsBusOptions& options);

// Parses "host:port" into a Fast DDS remote server list (server id 0, as started by
// `fastdds discovery -i 0`); kInvalidArgument naming the address if it is not one.
Status ParseDiscoveryServer(const std::string& address,
                            eprosima::fastdds::rtps::RemoteServerList_t* servers);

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

// The participant QoS of `options` (validated): exactly one transport, the lease, and the
// discovery server client settings for UDP.
Status MakeParticipantQos(const DdsBusOptions& options,
                          eprosima::fastdds::dds::DomainParticipantQos* qos);

// The writer / reader QoS of `kind` (table in docs/bus.md). A kLatestState reader keeps the
// last `latest_depth` messages (its subscriber's queue capacity), its writer the last one: a
// burst from several writers (a STOP from one, the learner's next RUN from another) reaches
// the subscriber's queue whole, not only its newest message.
eprosima::fastdds::dds::DataWriterQos MakeWriterQos(QosKind kind, const DdsBusOptions& options);
eprosima::fastdds::dds::DataReaderQos MakeReaderQos(QosKind kind, const DdsBusOptions& options,
                                                    int latest_depth = 1);

// Turns Fast DDS's intraprocess delivery off for the whole process (see dds_qos.cc).
void DisableIntraprocessDelivery();

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_DDS_QOS_H_
