#include "common/nn/weights_io.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <array>
#include <bit>
#include <cstdio>
#include <cstring>

#include "common/util/files.h"

namespace rgmt::nn {
namespace {

static_assert(std::endian::native == std::endian::little, "the weights format is little-endian");

constexpr char kMagic[8] = {'R', 'G', 'M', 'T', 'W', 'G', 'T', '\0'};
constexpr size_t kPrefixSize = 32;  // magic, version, flags, file_size, header_size
constexpr size_t kTrailerSize = 4;  // CRC-32
constexpr size_t kAlign = 64;       // block data alignment
constexpr uint8_t kInt = 1;
constexpr uint8_t kDouble = 2;

size_t AlignUp(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

class Writer {
 public:
  template <typename T>
  void Put(T value) {
    char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    out_.append(raw, sizeof(T));
  }
  void Str(std::string_view s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size()));
    out_.append(s);
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Bounds-checked little-endian reads from [pos, end) of a buffer.
class Reader {
 public:
  Reader(std::string_view bytes, size_t pos, size_t end, const std::string& source)
      : bytes_(bytes), pos_(pos), end_(end), source_(source) {}
  template <typename T>
  Status Get(T* value, const char* what) {
    if (end_ - pos_ < sizeof(T)) return Short(what);
    std::memcpy(value, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return OkStatus();
  }
  Status Str(std::string* s, const char* what) {
    uint32_t len = 0;
    RGMT_RETURN_IF_ERROR(Get(&len, what));
    if (end_ - pos_ < len) return Short(what);
    s->assign(bytes_.data() + pos_, len);
    pos_ += len;
    return OkStatus();
  }

 private:
  Status Short(const char* what) const {
    return DataLossError(source_ + ": header ends inside " + what + " at byte " +
                         std::to_string(pos_));
  }
  std::string_view bytes_;
  size_t pos_;
  size_t end_;
  const std::string& source_;
};

std::string Hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", v);
  return buf;
}

std::string Header(const WeightsFile& file, const std::vector<uint64_t>& offsets) {
  Writer w;
  std::string config_text;
  google::protobuf::TextFormat::PrintToString(file.config, &config_text);
  w.Str(config_text);
  w.Put<uint32_t>(static_cast<uint32_t>(file.scalars.size()));
  for (const auto& [key, value] : file.scalars) {
    w.Str(key);
    if (const int64_t* i = std::get_if<int64_t>(&value)) {
      w.Put<uint8_t>(kInt);
      w.Put<int64_t>(*i);
    } else {
      w.Put<uint8_t>(kDouble);
      w.Put<double>(std::get<double>(value));
    }
  }
  w.Put<uint32_t>(static_cast<uint32_t>(file.blocks.size()));
  for (size_t b = 0; b < file.blocks.size(); ++b) {
    const WeightsBlock& block = file.blocks[b];
    w.Str(block.name);
    w.Put<uint64_t>(offsets[b]);
    w.Put<uint64_t>(static_cast<uint64_t>(block.data.size()));
    w.Put<uint32_t>(static_cast<uint32_t>(block.tensors.size()));
    for (const TensorSpec& t : block.tensors) {
      w.Str(t.name);
      w.Put<uint64_t>(static_cast<uint64_t>(t.offset));
      w.Put<uint32_t>(static_cast<uint32_t>(t.rows));
      w.Put<uint32_t>(static_cast<uint32_t>(t.cols));
    }
  }
  return std::move(w.bytes());
}

Status ParseScalars(Reader* r, const std::string& source, WeightsFile* file) {
  uint32_t count = 0;
  RGMT_RETURN_IF_ERROR(r->Get(&count, "the scalar count"));
  for (uint32_t i = 0; i < count; ++i) {
    std::string key;
    uint8_t type = 0;
    RGMT_RETURN_IF_ERROR(r->Str(&key, "a scalar name"));
    RGMT_RETURN_IF_ERROR(r->Get(&type, "a scalar type"));
    if (type == kInt) {
      int64_t v = 0;
      RGMT_RETURN_IF_ERROR(r->Get(&v, "a scalar value"));
      file->scalars.emplace_back(key, v);
    } else if (type == kDouble) {
      double v = 0;
      RGMT_RETURN_IF_ERROR(r->Get(&v, "a scalar value"));
      file->scalars.emplace_back(key, v);
    } else {
      return DataLossError(source + ": scalar " + key + " has unknown type " +
                           std::to_string(type));
    }
  }
  return OkStatus();
}

Status ParseBlock(Reader* r, std::string_view bytes, size_t data_begin, size_t data_end,
                  const std::string& source, WeightsBlock* block) {
  uint64_t offset = 0, size = 0;
  uint32_t tensors = 0;
  RGMT_RETURN_IF_ERROR(r->Str(&block->name, "a block name"));
  RGMT_RETURN_IF_ERROR(r->Get(&offset, "a block offset"));
  RGMT_RETURN_IF_ERROR(r->Get(&size, "a block size"));
  RGMT_RETURN_IF_ERROR(r->Get(&tensors, "a tensor count"));
  if (offset % kAlign != 0 || offset < data_begin || offset > data_end ||
      size > (data_end - offset) / sizeof(float)) {
    return DataLossError(source + ": block " + block->name + " (" + std::to_string(size) +
                         " floats at byte " + std::to_string(offset) +
                         ") lies outside the data section");
  }
  for (uint32_t t = 0; t < tensors; ++t) {
    TensorSpec spec;
    uint64_t t_offset = 0;
    uint32_t rows = 0, cols = 0;
    RGMT_RETURN_IF_ERROR(r->Str(&spec.name, "a tensor name"));
    RGMT_RETURN_IF_ERROR(r->Get(&t_offset, "a tensor offset"));
    RGMT_RETURN_IF_ERROR(r->Get(&rows, "a tensor shape"));
    RGMT_RETURN_IF_ERROR(r->Get(&cols, "a tensor shape"));
    if (t_offset > size || static_cast<uint64_t>(rows) * cols > size - t_offset) {
      return DataLossError(source + ": tensor " + spec.name + " lies outside block " + block->name);
    }
    spec.offset = static_cast<Index>(t_offset);
    spec.rows = rows;
    spec.cols = cols;
    block->tensors.push_back(std::move(spec));
  }
  block->data.resize(static_cast<Index>(size));
  if (size > 0) std::memcpy(block->data.data(), bytes.data() + offset, size * sizeof(float));
  return OkStatus();
}

}  // namespace

uint32_t Crc32(std::string_view bytes) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char byte : bytes) crc = table[(crc ^ byte) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

const WeightsBlock* WeightsFile::FindBlock(const std::string& name) const {
  for (const WeightsBlock& b : blocks) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

std::optional<int64_t> WeightsFile::GetInt(const std::string& key) const {
  for (const auto& [k, v] : scalars) {
    if (k == key && std::holds_alternative<int64_t>(v)) return std::get<int64_t>(v);
  }
  return std::nullopt;
}

std::optional<double> WeightsFile::GetDouble(const std::string& key) const {
  for (const auto& [k, v] : scalars) {
    if (k == key && std::holds_alternative<double>(v)) return std::get<double>(v);
  }
  return std::nullopt;
}

void WeightsFile::SetInt(const std::string& key, int64_t value) {
  for (auto& [k, v] : scalars) {
    if (k == key) {
      v = value;
      return;
    }
  }
  scalars.emplace_back(key, value);
}

void WeightsFile::SetDouble(const std::string& key, double value) {
  for (auto& [k, v] : scalars) {
    if (k == key) {
      v = value;
      return;
    }
  }
  scalars.emplace_back(key, value);
}

std::string EncodeWeights(const WeightsFile& file) {
  for (const WeightsBlock& b : file.blocks) {
    for (const TensorSpec& t : b.tensors) {
      RGMT_CHECK(t.offset >= 0 && t.offset + t.size() <= b.data.size())
          << "tensor " << t.name << " outside block " << b.name;
    }
  }
  // The header's length does not depend on the offsets it carries: size it, then place.
  std::vector<uint64_t> offsets(file.blocks.size(), 0);
  const size_t header_size = Header(file, offsets).size();
  size_t pos = AlignUp(kPrefixSize + header_size);
  for (size_t b = 0; b < file.blocks.size(); ++b) {
    offsets[b] = pos;
    pos = AlignUp(pos + file.blocks[b].data.size() * sizeof(float));
  }
  const size_t data_end = file.blocks.empty()
                              ? kPrefixSize + header_size
                              : offsets.back() + file.blocks.back().data.size() * sizeof(float);
  Writer w;
  w.bytes().append(kMagic, sizeof(kMagic));
  w.Put<uint32_t>(kWeightsFormatVersion);
  w.Put<uint32_t>(0);
  w.Put<uint64_t>(data_end + kTrailerSize);
  w.Put<uint64_t>(header_size);
  w.bytes() += Header(file, offsets);
  std::string& out = w.bytes();
  for (size_t b = 0; b < file.blocks.size(); ++b) {
    out.resize(offsets[b], '\0');
    const Eigen::VectorXf& data = file.blocks[b].data;
    out.append(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(float));
  }
  w.Put<uint32_t>(Crc32(out));
  return std::move(out);
}

namespace {

// Checks magic, version, size and checksum; returns the header size.
StatusOr<uint64_t> CheckEnvelope(std::string_view bytes, const std::string& source) {
  const bool magic_ok =
      bytes.size() >= sizeof(kMagic) && std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) == 0;
  if (bytes.size() >= sizeof(kMagic) && !magic_ok) {
    return InvalidArgumentError(source + ": not an rgmt weights file (bad magic)");
  }
  if (bytes.size() < kPrefixSize + kTrailerSize || !magic_ok) {
    return DataLossError(source + ": truncated: " + std::to_string(bytes.size()) +
                         " bytes, a weights file has at least " +
                         std::to_string(kPrefixSize + kTrailerSize));
  }
  uint32_t version = 0;
  uint64_t file_size = 0, header_size = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  std::memcpy(&file_size, bytes.data() + 16, 8);
  std::memcpy(&header_size, bytes.data() + 24, 8);
  if (version != kWeightsFormatVersion) {
    return InvalidArgumentError(source + ": weights format version " + std::to_string(version) +
                                ", this build reads version " +
                                std::to_string(kWeightsFormatVersion));
  }
  if (bytes.size() < file_size) {
    return DataLossError(source + ": truncated: the header says " + std::to_string(file_size) +
                         " bytes, the file has " + std::to_string(bytes.size()));
  }
  if (bytes.size() > file_size) {
    return DataLossError(source + ": " + std::to_string(bytes.size() - file_size) +
                         " unexpected bytes after the end of the weights (" +
                         std::to_string(file_size) + " bytes)");
  }
  uint32_t stored_crc = 0;
  std::memcpy(&stored_crc, bytes.data() + file_size - kTrailerSize, kTrailerSize);
  const uint32_t crc = Crc32(bytes.substr(0, file_size - kTrailerSize));
  if (crc != stored_crc) {
    return DataLossError(source + ": checksum mismatch (stored " + Hex(stored_crc) + ", computed " +
                         Hex(crc) + "): the file is corrupted");
  }
  if (header_size > file_size - kTrailerSize - kPrefixSize) {
    return DataLossError(source + ": header size " + std::to_string(header_size) +
                         " exceeds the file");
  }
  return header_size;
}

}  // namespace

StatusOr<WeightsFile> DecodeWeights(std::string_view bytes, const std::string& source) {
  RGMT_ASSIGN_OR_RETURN(const uint64_t header_size, CheckEnvelope(bytes, source));
  const size_t header_end = kPrefixSize + header_size;
  const size_t data_end = bytes.size() - kTrailerSize;
  Reader r(bytes, kPrefixSize, header_end, source);
  WeightsFile file;
  std::string config_text;
  RGMT_RETURN_IF_ERROR(r.Str(&config_text, "the config"));
  // Errors go into the Status, not to protobuf's log on stderr.
  struct FirstError : google::protobuf::io::ErrorCollector {
    std::string text;
    void AddError(int line, int column, const std::string& message) override {
      if (text.empty())
        text = std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " + message;
    }
  } first_error;
  google::protobuf::TextFormat::Parser parser;
  parser.RecordErrorsTo(&first_error);
  if (!parser.ParseFromString(config_text, &file.config)) {
    return InvalidArgumentError(source + ": the embedded policy config does not parse (" +
                                first_error.text + ")");
  }
  RGMT_RETURN_IF_ERROR(ParseScalars(&r, source, &file));
  uint32_t blocks = 0;
  RGMT_RETURN_IF_ERROR(r.Get(&blocks, "the block count"));
  for (uint32_t b = 0; b < blocks; ++b) {
    WeightsBlock block;
    RGMT_RETURN_IF_ERROR(ParseBlock(&r, bytes, header_end, data_end, source, &block));
    file.blocks.push_back(std::move(block));
  }
  return file;
}

Status WriteWeightsFile(const std::string& path, const WeightsFile& file) {
  return WriteFileAtomic(path, EncodeWeights(file));
}

StatusOr<WeightsFile> ReadWeightsFile(const std::string& path) {
  RGMT_ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  return DecodeWeights(bytes, path);
}

}  // namespace rgmt::nn
