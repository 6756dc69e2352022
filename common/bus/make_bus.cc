#include "common/bus/make_bus.h"

#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "common/bus/in_memory_bus.h"

namespace rgmt::bus {

namespace {
Status CheckNonce(const config::RuntimeConfig& runtime) {
  for (char c : runtime.run_nonce()) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') {
      return InvalidArgumentError("runtime.run_nonce '" + runtime.run_nonce() + "' has '" +
                                  std::string(1, c) + "': only [A-Za-z0-9_-] are allowed");
    }
  }
  return OkStatus();
}
}  // namespace

std::string BusRunId(const config::RuntimeConfig& runtime, const std::string& run_id) {
  return runtime.run_nonce().empty() ? run_id : run_id + "." + runtime.run_nonce();
}

int RunDomainId(const std::string& bus_run_id) {
  uint32_t h = 2166136261u;
  for (unsigned char c : bus_run_id) h = (h ^ c) * 16777619u;
  return 1 + static_cast<int>(h % 99u);
}

std::string NewRunNonce() {
  unsigned char bytes[6] = {};
  bool got = false;
  if (FILE* f = std::fopen("/dev/urandom", "rb")) {
    got = std::fread(bytes, 1, sizeof(bytes), f) == sizeof(bytes);
    std::fclose(f);
  }
  if (!got) {
    uint64_t x =
        static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
        (static_cast<uint64_t>(::getpid()) << 40);
    for (unsigned char& b : bytes) {
      b = static_cast<unsigned char>(x);
      x = (x >> 8) | (x << 56);
    }
  }
  char hex[2 * sizeof(bytes) + 1];
  for (size_t i = 0; i < sizeof(bytes); ++i) std::snprintf(hex + 2 * i, 3, "%02x", bytes[i]);
  return hex;
}

StatusOr<DdsBusOptions> DdsBusOptionsFromConfig(const config::RuntimeConfig& runtime,
                                                const std::string& run_id,
                                                const std::string& role) {
  RGMT_RETURN_IF_ERROR(CheckNonce(runtime));
  DdsBusOptions o;
  o.run_id = BusRunId(runtime, run_id);
  o.domain_id =
      runtime.bus().dds_domain_id() >= 0 ? runtime.bus().dds_domain_id() : RunDomainId(o.run_id);
  switch (runtime.bus().transport()) {
    case config::TRANSPORT_UNSET:
    case config::SHM:
      o.transport = DdsTransport::kShm;
      break;
    case config::UDP:
      o.transport = DdsTransport::kUdp;
      o.discovery_server = runtime.bus().discovery_server();
      for (size_t at = 0; at < runtime.bus().initial_peers().size();) {
        size_t comma = runtime.bus().initial_peers().find(',', at);
        if (comma == std::string::npos) comma = runtime.bus().initial_peers().size();
        std::string host = runtime.bus().initial_peers().substr(at, comma - at);
        host.erase(0, host.find_first_not_of(' '));
        host.erase(host.find_last_not_of(' ') + 1);
        if (!host.empty()) o.initial_peers.push_back(host);
        at = comma + 1;
      }
      o.initial_peers_range = runtime.bus().initial_peers_range();
      break;
    default:
      return InvalidArgumentError("runtime.bus.transport (" +
                                  config::Transport_Name(runtime.bus().transport()) +
                                  ") is not a DDS transport");
  }
  o.shm_segment_bytes = static_cast<size_t>(runtime.bus().shm_segment_mb()) << 20;
  o.lease_duration_s = runtime.bus().lease_duration_s();
  if (const char* env = std::getenv("RGMT_DDS_LOCALHOST_ONLY"); env && std::string(env) == "1") {
    o.localhost_only = true;
  }
  o.security_dir = runtime.security().dir();
  o.security_role = role;
  if (!o.security_dir.empty() && role.empty()) {
    return InvalidArgumentError("runtime.security.dir (" + o.security_dir +
                                ") is set, but this bus has no security role");
  }
  if (Status s = o.Validate(); !s.ok()) return s.WithPrefix("runtime");
  return o;
}

StatusOr<std::unique_ptr<Bus>> MakeBus(const config::RuntimeConfig& runtime,
                                       const std::string& run_id, const std::string& role) {
  RGMT_RETURN_IF_ERROR(CheckNonce(runtime));
  if (runtime.bus().transport() == config::INPROCESS) {
    if (!runtime.security().dir().empty()) {
      return InvalidArgumentError(
          "runtime.security.dir secures the DDS bus; transport INPROCESS has none");
    }
    InMemoryBusOptions o;
    o.run_id = BusRunId(runtime, run_id);
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<InMemoryBus> bus, InMemoryBus::Create(std::move(o)));
    return std::unique_ptr<Bus>(std::move(bus));
  }
  RGMT_ASSIGN_OR_RETURN(DdsBusOptions options, DdsBusOptionsFromConfig(runtime, run_id, role));
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<DdsBus> bus, DdsBus::Create(std::move(options)));
  return std::unique_ptr<Bus>(std::move(bus));
}

}  // namespace rgmt::bus
