// DdsBus: the bus between processes, over Fast DDS 2.9.1 (one DomainParticipant per bus; one
// bus per process is the intent). Transports are exclusive, never mixed (a participant
// fragments at the smallest max_message_size of all its transports):
//   kShm: shared memory only, one big segment, max_message_size above the biggest message;
//         discovery over shared memory too. One host.
//   kUdp: UDPv4 only, 64 KB datagrams (messages are fragmented), large socket buffers;
//         discovery through the Fast DDS Discovery Server when `discovery_server` is set.
// QoS per QosKind, memory policy and every measured trap are in docs/bus.md.
//
// Readers run on their own thread (a WaitSet) that moves samples into the subscriber's
// bounded queue; nothing runs in DDS listener threads. Publishers and subscribers keep the
// participant alive: they may outlive the DdsBus object. This header has no Fast DDS types.
#ifndef RGMT_COMMON_BUS_DDS_BUS_H_
#define RGMT_COMMON_BUS_DDS_BUS_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/bus/bus.h"
#include "common/util/status.h"

namespace rgmt::bus {

enum class DdsTransport { kShm, kUdp };

struct DdsBusOptions {
  std::string run_id = "rgmt";  // topics are "rgmt/<run_id>/<topic>"
  int domain_id = 0;            // DDS domain, 0..232 (ports 7400 + 250 * id)
  DdsTransport transport = DdsTransport::kShm;
  // kShm: this participant's shared-memory segment (bytes). It holds every message this
  // process has in flight; >= 2 x the biggest message (Fast DDS's default, 512 KiB, is a trap).
  size_t shm_segment_bytes = size_t{64} << 20;
  // Largest message (bytes) a publisher accepts; the bound of BytesType. Messages up to
  // min(this, shm_segment_bytes / 2) travel over SHM unfragmented.
  size_t max_message_bytes = size_t{64} << 20;
  // kUdp: "host:port" of a `fastdds discovery` server; empty = simple (multicast) discovery.
  std::string discovery_server;
  // kUdp without discovery_server: unicast discovery to these IPv4 hosts, at the ports of
  // participant ids 0 .. initial_peers_range - 1 on each (empty: multicast).
  std::vector<std::string> initial_peers;
  int initial_peers_range = 32;
  // kUdp: send and listen on 127.0.0.1 only (tests); nothing leaves the machine.
  bool localhost_only = false;
  // Participant lease (s): how long a dead peer (SIGKILL) is believed alive. A reliable
  // keep-all writer stops waiting for a dead reader's acknowledgements only after it.
  double lease_duration_s = 2.0;
  // kStream: writer and reader history (messages) before Publish blocks. Each in-flight
  // message costs its size in each history; the subscriber's own queue comes on top.
  int stream_depth = 4;
  // kBestEffort: reader history (messages).
  int best_effort_depth = 8;
  // Reliable writers' heartbeat period (s): how soon a reader is asked to acknowledge.
  double heartbeat_period_s = 0.1;
  // Publish waits in slices of this many seconds (the writer's max_blocking_time), so a
  // call may overrun its timeout by up to one slice.
  double publish_slice_s = 0.05;
  // kUdp: socket send and receive buffer sizes (bytes); the kernel caps them at
  // net.core.wmem_max / rmem_max.
  size_t udp_socket_buffer_bytes = size_t{4} << 20;
  // Same-host data-sharing (zero-copy delivery from the writer's history). Off by default:
  // it preallocates depth x max_message_bytes per endpoint and leaves
  // /dev/shm/fast_datasharing_* files behind a killed process.
  bool data_sharing = false;
  // DDS-Security (common/bus/security.h): a folder of `rgmt security init` and this
  // process's role in it (coordinator, learner, actor, deploy). Set, the participant
  // authenticates with DIR/<role>/cert.pem, encrypts and signs what it sends, refuses
  // participants that do not authenticate with DIR/ca.pem, and may publish only its role's
  // topics; data_sharing is then off (it would bypass the encryption).
  std::string security_dir;
  std::string security_role;

  Status Validate() const;
};

class DdsBus final : public Bus {
 public:
  // A participant on `options.domain_id`. kInvalidArgument if the options do not validate;
  // kInternal if Fast DDS refuses the participant.
  static StatusOr<std::unique_ptr<DdsBus>> Create(DdsBusOptions options);
  ~DdsBus() override;

  StatusOr<std::unique_ptr<Publisher>> CreatePublisher(const std::string& topic,
                                                       QosKind qos) override;
  StatusOr<std::unique_ptr<Subscriber>> CreateSubscriber(const std::string& topic, QosKind qos,
                                                         int queue_capacity) override;
  size_t max_message_bytes() const override { return options_.max_message_bytes; }
  const DdsBusOptions& options() const { return options_; }
  // Secured bus: remote participants refused so far (no certificate, a certificate of
  // another CA, or a failed handshake); each is logged once as a warning. 0 on an open bus.
  uint64_t refused_participants() const;

  class Participant;  // the DDS entities, shared with the endpoints

 private:
  DdsBus(DdsBusOptions options, std::shared_ptr<Participant> participant);
  DdsBusOptions options_;
  std::shared_ptr<Participant> participant_;
};

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_DDS_BUS_H_
