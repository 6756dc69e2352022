// MakeBus: the bus a process of a run uses, from the run config's RuntimeConfig.
#ifndef RGMT_COMMON_BUS_MAKE_BUS_H_
#define RGMT_COMMON_BUS_MAKE_BUS_H_

#include <memory>
#include <string>

#include "common/bus/bus.h"
#include "common/bus/dds_bus.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::bus {

// The run's identity on the bus: "<run_id>.<runtime.run_nonce>", or `run_id` when the nonce
// is empty. Every bus of MakeBus / DdsBusOptionsFromConfig has it as its run_id().
std::string BusRunId(const config::RuntimeConfig& runtime, const std::string& run_id);

// The DDS domain of a run whose runtime.bus.dds_domain_id is -1: 1 + (FNV-1a of `bus_run_id`)
// mod 99. Every process of the run (and a tool given its run id and nonce) derives the same.
int RunDomainId(const std::string& bus_run_id);

// A fresh nonce for runtime.run_nonce: 12 hex digits from /dev/urandom (the clock and pid if
// that cannot be read).
std::string NewRunNonce();

// The DdsBusOptions of `runtime` for BusRunId(runtime, run_id): dds_domain_id (or, at -1,
// RunDomainId(BusRunId(...))), transport (SHM or UDP; unset
// is SHM), discovery_server (UDP), shm_segment_mb, lease_duration_s. The environment can
// narrow it for tests: RGMT_DDS_LOCALHOST_ONLY=1 pins UDP to 127.0.0.1.
// kInvalidArgument for INPROCESS (no DDS) or options that do not validate.
// With runtime.security.dir set, the bus is secured as `role` (coordinator, learner, actor,
// deploy; common/bus/security.h); kInvalidArgument without a role, kNotFound for a missing file.
StatusOr<DdsBusOptions> DdsBusOptionsFromConfig(const config::RuntimeConfig& runtime,
                                                const std::string& run_id,
                                                const std::string& role = "");

// transport INPROCESS: an InMemoryBus on the process-wide default domain (every MakeBus of
// the process talks to every other); SHM / UDP (or unset: SHM): a DdsBus. Errors as
// DdsBusOptionsFromConfig and DdsBus::Create.
StatusOr<std::unique_ptr<Bus>> MakeBus(const config::RuntimeConfig& runtime,
                                       const std::string& run_id, const std::string& role = "");

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_MAKE_BUS_H_
