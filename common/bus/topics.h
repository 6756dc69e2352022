// The run's bus topics, one row each: the name under rgmt/<bus run id>/, the QoS every
// endpoint of it uses, and the security roles that may publish it (the permissions that
// `rgmt security init` signs and the check a secured DdsBus makes follow this table). The
// message type and the receiver's checks are protocol's (common/protocol/protocol.h names
// each row as a typed protocol::Topic).
//
// Adding a topic: a row here, a protocol::Topic<Msg> naming it, and the endpoints that use
// that descriptor; the tests check that every row has a descriptor and a permission.
#ifndef RGMT_COMMON_BUS_TOPICS_H_
#define RGMT_COMMON_BUS_TOPICS_H_

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/bus/bus.h"

namespace rgmt::bus {

// The security roles as bits (SecurityRoles() lists their names in this order).
enum RoleBit : uint8_t {
  kCoordinatorRole = 1 << 0,
  kLearnerRole = 1 << 1,
  kActorRole = 1 << 2,
  kDeployRole = 1 << 3,  // rgmt deploy and rgmt stream
};

struct TopicSpec {
  std::string_view name;
  QosKind qos;
  uint8_t publishers;  // RoleBit mask
};

inline constexpr TopicSpec kRunTopics[] = {
    {"weights", QosKind::kLatestState, kLearnerRole},  // the policy after each update
    {"control", QosKind::kLatestState, kLearnerRole},  // RUN after each update, STOP at the end
    {"sampling", QosKind::kLatestState, kCoordinatorRole},  // the per-bin sampling table
    {"trajectories", QosKind::kStream, kActorRole},         // rollout chunks for the learner
    {"episodes", QosKind::kStream, kActorRole},             // finished episodes for the coordinator
    {"heartbeats", QosKind::kBestEffort, kActorRole},       // actor liveness
    {"mocap", QosKind::kStream, kDeployRole},               // a live reference stream
};

// The row named `name`; in a constant expression an unknown name does not compile.
constexpr const TopicSpec& RunTopic(std::string_view name) {
  for (const TopicSpec& t : kRunTopics) {
    if (t.name == name) return t;
  }
  throw "bus::RunTopic: no such topic in kRunTopics";
}

// The rows `role` (a SecurityRoles() name) may publish, in table order; kInvalidArgument for
// an unknown role.
StatusOr<std::vector<std::string>> RolePublishTopics(const std::string& role);

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_TOPICS_H_
