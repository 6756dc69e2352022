// InMemoryBus: the bus inside one process (tests, `rgmt train --in-process`), with the
// QoS semantics of DdsBus: a latest-state late joiner gets the last message while its
// publisher lives; a stream publisher waits for room in every subscriber's queue (and drops,
// counted, when its timeout runs out); best effort drops the oldest queued message.
#ifndef RGMT_COMMON_BUS_IN_MEMORY_BUS_H_
#define RGMT_COMMON_BUS_IN_MEMORY_BUS_H_

#include <cstddef>
#include <memory>
#include <string>

#include "common/bus/bus.h"
#include "common/util/status.h"

namespace rgmt::bus {

// The space in which in-memory buses meet (the analogue of a DDS domain). Opaque.
class InMemoryDomain;

struct InMemoryBusOptions {
  std::string run_id = "rgmt";           // topics are "rgmt/<run_id>/<topic>"
  size_t max_message_bytes = 64u << 20;  // larger messages are refused (kInvalidArgument)
  // Buses with the same domain see each other's topics; null = the process-wide default.
  std::shared_ptr<InMemoryDomain> domain;
  Status Validate() const;
};

class InMemoryBus final : public Bus {
 public:
  // kInvalidArgument if `options` do not validate.
  static StatusOr<std::unique_ptr<InMemoryBus>> Create(InMemoryBusOptions options);
  // A fresh domain, isolated from every other.
  static std::shared_ptr<InMemoryDomain> NewDomain();
  // The process-wide default domain.
  static std::shared_ptr<InMemoryDomain> DefaultDomain();

  StatusOr<std::unique_ptr<Publisher>> CreatePublisher(const std::string& topic,
                                                       QosKind qos) override;
  StatusOr<std::unique_ptr<Subscriber>> CreateSubscriber(const std::string& topic, QosKind qos,
                                                         int queue_capacity) override;
  size_t max_message_bytes() const override { return options_.max_message_bytes; }

 private:
  explicit InMemoryBus(InMemoryBusOptions options);
  InMemoryBusOptions options_;
};

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_IN_MEMORY_BUS_H_
