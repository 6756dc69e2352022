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
#include "common/bus/fastdds_workarounds.h"
#include "common/util/status.h"

namespace rgmt::bus {

// SHM max_message_size: the biggest message plus RTPS headers, capped at half the segment
// (a larger sample is fragmented into pieces of that size; it still arrives).
uint32_t ShmMaxMessageSize(const DdsBusOptions& options);

// Parses "host:port" into a Fast DDS remote server list (server id 0, as started by
// `fastdds discovery -i 0`); kInvalidArgument naming the address if it is not one.
Status ParseDiscoveryServer(const std::string& address,
                            eprosima::fastdds::rtps::RemoteServerList_t* servers);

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

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_DDS_QOS_H_
