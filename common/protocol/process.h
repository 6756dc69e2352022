// The shared front of the run's process mains (rgmt-actor, rgmt-learner, rgmt-coordinator):
// --config FILE and --set path=value (plus the process's own flags), RGMT_* environment
// overrides for cluster scripts, the bus of the run, SIGINT / SIGTERM as a stop request,
// and exit codes: 0 done, 1 runtime failure, 2 bad input (config, flags, files), 3 a full
// disk, 4 no progress, 5 a peer gone. SIGXFSZ is ignored: a file size limit is a write error (kResourceExhausted), not a kill.
//
// Environment (applied before --set, so flags win): RGMT_RUN_ID -> run_id,
// RGMT_TRANSPORT -> runtime.bus.transport (SHM | UDP), RGMT_DISCOVERY_SERVER ->
// runtime.bus.discovery_server (host:port), RGMT_DDS_DOMAIN -> runtime.bus.dds_domain_id,
// RGMT_RUN_NONCE -> runtime.run_nonce (the run's identity on the bus; rgmt.sbatch draws it),
// RGMT_SECURITY_DIR -> runtime.security.dir (the run's certificates; the bus role is the
// process name without "rgmt-"), RGMT_INITIAL_PEERS -> runtime.bus.initial_peers (UDP discovery
// by unicast to these hosts).
#ifndef RGMT_COMMON_PROTOCOL_PROCESS_H_
#define RGMT_COMMON_PROTOCOL_PROCESS_H_

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "common/bus/bus.h"
#include "common/util/flags.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::protocol {

// --set overrides from the RGMT_* variables above that are set.
std::vector<std::string> EnvironmentOverrides();

// 2 for bad input (kInvalidArgument, kNotFound, kFailedPrecondition, kDataLoss), 3 for a
// full disk (kResourceExhausted), 4 for a progress bound that ran out (kDeadlineExceeded:
// runtime.timing.no_progress_s), 5 for a peer that is gone (kAborted: runtime.timing.peer_lost_s), else 1.
// A supervisor retries none of 2, 3 and 4, and 5 only where it can bring the peer back (the
// node that runs the learner).
int ExitCodeFor(const Status& status);

using ProcessBody = std::function<Status(const config::RunConfig& config, bus::Bus* bus,
                                         const std::atomic<bool>* stop)>;

// Adds --config and --set to `flags`, parses `argc/argv`, loads the config, makes its bus and
// runs `body` with a stop flag that SIGINT / SIGTERM set. Returns the exit code; errors go to
// stderr as "<name>: message".
int ProcessMain(const std::string& name, int argc, char** argv, FlagParser& flags,
                const ProcessBody& body);

}  // namespace rgmt::protocol

#endif  // RGMT_COMMON_PROTOCOL_PROCESS_H_
