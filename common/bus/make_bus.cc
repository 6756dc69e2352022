#include "common/bus/make_bus.h"

#include <cstdlib>
#include <utility>

#include "common/bus/in_memory_bus.h"

namespace rgmt::bus {

StatusOr<DdsBusOptions> DdsBusOptionsFromConfig(const config::RuntimeConfig& runtime,
                                                const std::string& run_id) {
  DdsBusOptions o;
  o.run_id = run_id;
  o.domain_id = runtime.dds_domain_id();
  switch (runtime.transport()) {
    case config::TRANSPORT_UNSET:
    case config::SHM:
      o.transport = DdsTransport::kShm;
      break;
    case config::UDP:
      o.transport = DdsTransport::kUdp;
      o.discovery_server = runtime.discovery_server();
      break;
    default:
      return InvalidArgumentError("runtime.transport (" +
                                  config::Transport_Name(runtime.transport()) +
                                  ") is not a DDS transport");
  }
  o.shm_segment_bytes = static_cast<size_t>(runtime.shm_segment_mb()) << 20;
  o.lease_duration_s = runtime.lease_duration_s();
  if (const char* env = std::getenv("RGMT_DDS_LOCALHOST_ONLY"); env && std::string(env) == "1") {
    o.localhost_only = true;
  }
  if (Status s = o.Validate(); !s.ok()) return s.WithPrefix("runtime");
  return o;
}

StatusOr<std::unique_ptr<Bus>> MakeBus(const config::RuntimeConfig& runtime,
                                       const std::string& run_id) {
  if (runtime.transport() == config::INPROCESS) {
    InMemoryBusOptions o;
    o.run_id = run_id;
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<InMemoryBus> bus, InMemoryBus::Create(std::move(o)));
    return std::unique_ptr<Bus>(std::move(bus));
  }
  RGMT_ASSIGN_OR_RETURN(DdsBusOptions options, DdsBusOptionsFromConfig(runtime, run_id));
  RGMT_ASSIGN_OR_RETURN(std::unique_ptr<DdsBus> bus, DdsBus::Create(std::move(options)));
  return std::unique_ptr<Bus>(std::move(bus));
}

}  // namespace rgmt::bus
