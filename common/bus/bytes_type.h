// BytesType: the one DDS topic type of the bus. Its payload is opaque bytes (a serialized
// protobuf message); protobuf is the only schema, so no fastddsgen. On the wire it is the
// little-endian CDR of the IDL `struct Bytes { sequence<octet, MAX> data; };`:
//   [0x00 0x01 0x00 0x00]  encapsulation header (CDR_LE, no options)
//   [uint32 length]        payload length, in the header's byte order
//   [length bytes]
// The type is bounded (is_bounded() is true, m_typeSize = max payload + 8) so that Fast DDS
// data-sharing can be turned on. A bounded type makes Fast DDS *preallocate* every history
// slot at m_typeSize under the PREALLOCATED(_WITH_REALLOC) memory policies, so DdsBus uses
// DYNAMIC_RESERVE unless data-sharing is on (see docs/bus.md).
//
// This header includes Fast DDS: only common/bus and the bus benchmark include it.
#ifndef RGMT_COMMON_BUS_BYTES_TYPE_H_
#define RGMT_COMMON_BUS_BYTES_TYPE_H_

#include <cstddef>
#include <cstdint>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <functional>
#include <string>
#include <string_view>

namespace google::protobuf {
class MessageLite;
}  // namespace google::protobuf

namespace rgmt::bus {

// What DataWriter::write and DataReader::take exchange with BytesType.
struct BytesSample {
  std::string_view out;  // write: the bytes to send (not owned; must outlive write())
  // write, instead of `out`: a message serialized straight into the payload; its size
  // (ByteSizeLong(), which caches the sizes SerializeWithCachedSizesToArray needs) in
  // `message_bytes`.
  const google::protobuf::MessageLite* message = nullptr;
  size_t message_bytes = 0;
  std::string in;          // take: the bytes received
  bool malformed = false;  // take: the header or the length did not fit the payload
};

class BytesType : public eprosima::fastdds::dds::TopicDataType {
 public:
  static constexpr const char* kTypeName = "rgmt::bus::Bytes";
  static constexpr uint32_t kHeaderBytes = 8;  // encapsulation + length
  // Largest payload any BytesType accepts (keeps m_typeSize in uint32 with room to spare).
  static constexpr size_t kMaxPayloadLimit = size_t{1} << 30;

  // `max_payload_bytes` in [1, kMaxPayloadLimit] (CHECKed).
  explicit BytesType(size_t max_payload_bytes);

  // Writes the sample's `out` (or its `message`); false if it is over the bound or does not
  // fit the payload buffer.
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  // Fills BytesSample::in; a payload that is too short or whose length field disagrees sets
  // BytesSample::malformed and still returns true, so the reader consumes and counts it.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  // No key: one instance per topic.
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle,
              bool force_md5) override;
  bool is_bounded() const override { return true; }
  bool is_plain() const override { return false; }

  size_t max_payload_bytes() const { return max_payload_bytes_; }

 private:
  size_t max_payload_bytes_;
};

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_BYTES_TYPE_H_
