#include "common/bus/dds_qos.h"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/utils/IPFinder.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/utils/md5.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "common/bus/fastdds_workarounds.h"
#include "common/bus/security.h"

namespace rgmt::bus {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastrtps::Duration_t;

namespace {

constexpr uint32_t kUdpMaxMessage = 65500;  // the UDP datagram limit

void SetCommonEndpointQos(const DdsBusOptions& o, rtps::MemoryManagementPolicy_t* policy,
                          dds::DataSharingQosPolicy* sharing) {
  // A bounded type makes PREALLOCATED(_WITH_REALLOC) reserve every history slot at the
  // type's maximum size; only data-sharing needs that.
  // Data-sharing hands the writer's history to readers directly: no encryption (off when secured).
  const bool sharing_on = o.data_sharing && o.security_dir.empty();
  *policy = sharing_on ? rtps::PREALLOCATED_MEMORY_MODE : rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
  if (sharing_on) {
    sharing->automatic();
  } else {
    sharing->off();
  }
}

void SetLimits(int depth, dds::ResourceLimitsQosPolicy* limits) {
  limits->max_samples = depth;
  limits->max_instances = 1;
  limits->max_samples_per_instance = depth;
  limits->allocated_samples = depth;
  limits->extra_samples = 1;
}

}  // namespace

// SHM max_message_size: the biggest message, capped at half the segment (a sample bigger
// than that is fragmented into pieces of that size; it still arrives).
uint32_t ShmMaxMessageSize(const DdsBusOptions& o) {
  const size_t wanted = o.max_message_bytes + (size_t{64} << 10);  // + RTPS headers
  const size_t cap = o.shm_segment_bytes / 2;
  return static_cast<uint32_t>(wanted < cap ? wanted : cap);
}

// Parses "host:port" into a Fast DDS remote server list (server id 0, as started by
// `fastdds discovery -i 0`).
Status ParseDiscoveryServer(const std::string& address,
                            eprosima::fastdds::rtps::RemoteServerList_t* servers) {
  const size_t colon = address.rfind(':');
  const std::string where = "discovery server '" + address + "'";
  if (colon == std::string::npos || colon == 0 || colon + 1 == address.size()) {
    return InvalidArgumentError(where + " must be host:port");
  }
  const std::string port_text = address.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (*end != '\0' || port < 1 || port > 65535) {
    return InvalidArgumentError(where + ": port (" + port_text + ") must be in 1..65535");
  }
  servers->clear();
  if (!eprosima::fastdds::rtps::load_environment_server_info(address, *servers) ||
      servers->empty()) {
    return InvalidArgumentError(where + ": Fast DDS could not resolve it (host:port, IPv4)");
  }
  return OkStatus();
}

// The QoS table of DESIGN.md section 2, shared by writers and readers (both Qos types have
// the same reliability / durability / history / resource-limit accessors).
template <typename Qos>
void SetKindQos(QosKind kind, const DdsBusOptions& o, int best_effort_depth, int latest_depth,
                Qos* q) {
  switch (kind) {
    case QosKind::kLatestState:
      q->reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
      q->durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q->history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q->history().depth = latest_depth;
      SetLimits(latest_depth, &q->resource_limits());
      break;
    case QosKind::kStream:
      q->reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
      q->durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q->history().kind = dds::KEEP_ALL_HISTORY_QOS;
      q->history().depth = o.stream_depth;
      SetLimits(o.stream_depth, &q->resource_limits());
      break;
    case QosKind::kBestEffort:
      q->reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
      q->durability().kind = dds::VOLATILE_DURABILITY_QOS;
      q->history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q->history().depth = best_effort_depth;
      SetLimits(best_effort_depth, &q->resource_limits());
      break;
  }
}

dds::DataWriterQos MakeWriterQos(QosKind kind, const DdsBusOptions& o) {
  dds::DataWriterQos q;
  SetCommonEndpointQos(o, &q.endpoint().history_memory_policy, &q.data_sharing());
  q.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
  q.reliability().max_blocking_time = Duration_t(o.publish_slice_s);
  q.reliable_writer_qos().times.heartbeatPeriod = Duration_t(o.heartbeat_period_s);
  SetKindQos(kind, o, /*best_effort_depth=*/1, /*latest_depth=*/1, &q);
  return q;
}

dds::DataReaderQos MakeReaderQos(QosKind kind, const DdsBusOptions& o, int latest_depth) {
  dds::DataReaderQos q;
  SetCommonEndpointQos(o, &q.endpoint().history_memory_policy, &q.data_sharing());
  SetKindQos(kind, o, o.best_effort_depth, std::max(1, latest_depth), &q);
  return q;
}

// The DDS-Security builtin plugins (PKI-DH, Access-Permissions, AES-GCM-GMAC) on the files
// of `o.security_role` in `o.security_dir`.
Status AddSecurityProperties(const DdsBusOptions& o, dds::DomainParticipantQos* pq) {
  RGMT_ASSIGN_OR_RETURN(SecurityFiles f, FindSecurityFiles(o.security_dir, o.security_role));
  auto& props = pq->properties().properties();
  const auto add = [&](const char* name, const std::string& value) {
    props.emplace_back(name, value);
  };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + f.identity_ca);
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + f.certificate);
  add("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + f.private_key);
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", "file://" + f.identity_ca);
  add("dds.sec.access.builtin.Access-Permissions.governance", "file://" + f.governance);
  add("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + f.permissions);
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  return OkStatus();
}

Status MakeParticipantQos(const DdsBusOptions& o, dds::DomainParticipantQos* pq) {
  // Participant announcements (SPDP) are plaintext even on a secured bus: no run id there.
  pq->name((o.security_dir.empty() ? "rgmt/" + o.run_id : "rgmt/secured/" + o.security_role) +
           "/pid" + std::to_string(::getpid()));
  if (!o.security_dir.empty()) RGMT_RETURN_IF_ERROR(AddSecurityProperties(o, pq));
  auto& discovery = pq->wire_protocol().builtin.discovery_config;
  discovery.leaseDuration = Duration_t(o.lease_duration_s);
  discovery.leaseDuration_announcementperiod = Duration_t(o.lease_duration_s / 3.0);
  pq->transport().use_builtin_transports = false;
  if (o.transport == DdsTransport::kShm) {
    const int id = FreshShmParticipantId(o.domain_id, "/dev/shm");
    if (id >= 0) pq->wire_protocol().participant_id = id;
    // Discovery by unicast too, to the participants already there: the SHM discovery port
    // (multicast, one ring for every participant) goes deaf in Fast DDS 2.9.1 after a few
    // SIGKILLs (docs/bus.md, "traps"), while each unicast port has one listener and stays sound.
    // The multicast port stays first (participants that start together find each other there):
    // a non-empty initial peer list replaces Fast DDS's default, which is that port alone.
    const auto shm_locator = [](uint32_t port, char type) {
      rtps::Locator_t l(LOCATOR_KIND_SHM, port);
      l.address[0] =
          static_cast<rtps::octet>(type);  // 'M'ulticast or 'U'nicast (Fast DDS's SHMLocator)
      l.address[1] = static_cast<rtps::octet>(FastDdsHostId());
      l.address[2] = static_cast<rtps::octet>(FastDdsHostId() >> 8);
      return l;
    };
    auto& peers = pq->wire_protocol().builtin.initialPeersList;
    peers.push_back(shm_locator(static_cast<uint32_t>(DomainPortBase(o.domain_id)), 'M'));
    for (uint32_t port : ShmMetatrafficPeers(o.domain_id, id, "/dev/shm"))
      peers.push_back(shm_locator(port, 'U'));
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    shm->segment_size(static_cast<uint32_t>(o.shm_segment_bytes));
    shm->max_message_size(ShmMaxMessageSize(o));
    pq->transport().user_transports.push_back(shm);
    return OkStatus();
  }
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->maxMessageSize = kUdpMaxMessage;
  udp->sendBufferSize = static_cast<uint32_t>(o.udp_socket_buffer_bytes);
  udp->receiveBufferSize = static_cast<uint32_t>(o.udp_socket_buffer_bytes);
  if (o.localhost_only) udp->interfaceWhiteList.emplace_back("127.0.0.1");
  pq->transport().user_transports.push_back(udp);
  pq->transport().send_socket_buffer_size = static_cast<uint32_t>(o.udp_socket_buffer_bytes);
  pq->transport().listen_socket_buffer_size = static_cast<uint32_t>(o.udp_socket_buffer_bytes);
  if (!o.discovery_server.empty()) {
    discovery.discoveryProtocol = rtps::DiscoveryProtocol_t::CLIENT;
    RGMT_RETURN_IF_ERROR(ParseDiscoveryServer(o.discovery_server, &discovery.m_DiscoveryServers));
  } else if (!o.initial_peers.empty()) {
    // simple discovery by unicast: a locator without a port stands for the metatraffic ports
    // of participant ids 0 .. maxInitialPeersRange - 1 on that host
    udp->maxInitialPeersRange = static_cast<uint32_t>(o.initial_peers_range);
    for (const std::string& host : o.initial_peers) {
      rtps::Locator_t peer;
      rtps::IPLocator::setIPv4(peer, host);
      pq->wire_protocol().builtin.initialPeersList.push_back(peer);
    }
  } else if (o.localhost_only) {
    // simple discovery without multicast on loopback: unicast initial peer 127.0.0.1
    rtps::Locator_t peer;
    rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
    pq->wire_protocol().builtin.initialPeersList.push_back(peer);
  }
  return OkStatus();
}

}  // namespace rgmt::bus
