#include "common/bus/bus.h"

#include <google/protobuf/message_lite.h>

namespace rgmt::bus {

Status Publisher::PublishMessage(const google::protobuf::MessageLite& message, Duration timeout) {
  std::string bytes;
  if (!message.SerializeToString(&bytes)) {
    return InvalidArgumentError("bus topic '" + topic() + "': a " + message.GetTypeName() +
                                " did not serialize (a required field is missing?)");
  }
  return Publish(bytes, timeout);
}

const char* QosKindName(QosKind kind) {
  switch (kind) {
    case QosKind::kLatestState:
      return "latest-state";
    case QosKind::kStream:
      return "stream";
    case QosKind::kBestEffort:
      return "best-effort";
  }
  return "unknown";
}

namespace {
bool IsNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.';
}
}  // namespace

Status ValidateRunId(const std::string& name) {
  if (name.empty() || name.size() > 100) {
    return InvalidArgumentError("bus run id '" + name + "' must have 1..100 characters");
  }
  for (char c : name) {
    if (!IsNameChar(c)) {
      return InvalidArgumentError("bus run id '" + name + "' has '" + std::string(1, c) +
                                  "': only [A-Za-z0-9_.-] are allowed");
    }
  }
  return OkStatus();
}

Status ValidateTopicName(const std::string& name) {
  if (name.empty() || name.size() > 128) {
    return InvalidArgumentError("bus topic '" + name + "' must have 1..128 characters");
  }
  if (name.front() == '/' || name.back() == '/' || name.find("//") != std::string::npos) {
    return InvalidArgumentError("bus topic '" + name +
                                "' must not start or end with '/' nor contain '//'");
  }
  for (char c : name) {
    if (!IsNameChar(c) && c != '/') {
      return InvalidArgumentError("bus topic '" + name + "' has '" + std::string(1, c) +
                                  "': only [A-Za-z0-9_.-/] are allowed");
    }
  }
  return OkStatus();
}

std::string FullTopicName(const std::string& run_id, const std::string& topic) {
  return "rgmt/" + run_id + "/" + topic;
}

}  // namespace rgmt::bus
