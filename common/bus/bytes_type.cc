#include "common/bus/bytes_type.h"

#include <fastdds/rtps/common/SerializedPayload.h>
#include <google/protobuf/message_lite.h>

#include <cstring>

#include "common/util/status.h"

namespace rgmt::bus {

namespace {
using eprosima::fastrtps::rtps::SerializedPayload_t;

void PutU32Le(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
  p[2] = static_cast<uint8_t>(v >> 16);
  p[3] = static_cast<uint8_t>(v >> 24);
}

uint32_t GetU32(const uint8_t* p, bool little_endian) {
  if (little_endian) {
    return uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
  }
  return uint32_t{p[3]} | uint32_t{p[2]} << 8 | uint32_t{p[1]} << 16 | uint32_t{p[0]} << 24;
}
}  // namespace

BytesType::BytesType(size_t max_payload_bytes) : max_payload_bytes_(max_payload_bytes) {
  RGMT_CHECK(max_payload_bytes >= 1 && max_payload_bytes <= kMaxPayloadLimit)
      << "max_payload_bytes " << max_payload_bytes;
  setName(kTypeName);
  m_typeSize = static_cast<uint32_t>(max_payload_bytes + kHeaderBytes);
  m_isGetKeyDefined = false;
  // No XTypes type object: our schema is protobuf.
  auto_fill_type_object(false);
  auto_fill_type_information(false);
}

bool BytesType::serialize(void* data, SerializedPayload_t* payload) {
  const auto* sample = static_cast<const BytesSample*>(data);
  const size_t n = sample->message ? sample->message_bytes : sample->out.size();
  if (n > max_payload_bytes_ || payload->max_size < n + kHeaderBytes) return false;
  uint8_t* p = payload->data;
  p[0] = 0x00;  // CDR_LE, big-endian encoded as the spec says
  p[1] = 0x01;
  p[2] = 0x00;  // options
  p[3] = 0x00;
  PutU32Le(p + 4, static_cast<uint32_t>(n));
  if (sample->message != nullptr) {
    sample->message->SerializeWithCachedSizesToArray(p + kHeaderBytes);
  } else if (n > 0) {
    std::memcpy(p + kHeaderBytes, sample->out.data(), n);
  }
  payload->length = static_cast<uint32_t>(n + kHeaderBytes);
  payload->encapsulation = CDR_LE;
  return true;
}

bool BytesType::deserialize(SerializedPayload_t* payload, void* data) {
  auto* sample = static_cast<BytesSample*>(data);
  sample->in.clear();
  sample->malformed = true;
  if (payload->data == nullptr || payload->length < kHeaderBytes) return true;
  const uint8_t* p = payload->data;
  // Encapsulation id: 0x0000 CDR_BE, 0x0001 CDR_LE; anything else is not ours.
  if (p[0] != 0x00 || (p[1] != 0x00 && p[1] != 0x01)) return true;
  const uint32_t n = GetU32(p + 4, p[1] == 0x01);
  if (n > payload->length - kHeaderBytes) return true;
  sample->in.assign(reinterpret_cast<const char*>(p + kHeaderBytes), n);
  sample->malformed = false;
  return true;
}

std::function<uint32_t()> BytesType::getSerializedSizeProvider(void* data) {
  const auto* sample = static_cast<const BytesSample*>(data);
  const size_t n = sample->message ? sample->message_bytes : sample->out.size();
  const size_t bound = max_payload_bytes_;
  // An oversized sample asks for the bound; serialize() then refuses it.
  return [n, bound]() { return static_cast<uint32_t>((n > bound ? bound : n) + kHeaderBytes); };
}

void* BytesType::createData() { return new BytesSample(); }

void BytesType::deleteData(void* data) { delete static_cast<BytesSample*>(data); }

bool BytesType::getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) { return false; }

}  // namespace rgmt::bus
