// The weights file (format documented in docs/weights_format.md, version 1): named float32
// blocks (a network's flat parameter vector, optimizer moments) with their tensor tables,
// the policy config they belong to (protobuf text), typed scalars (observation sizes,
// optimizer steps, learner counters) and a CRC-32. Policies, critics and checkpoints are all
// such files (network_io.h maps networks to them); a truncated or corrupted file fails with a
// Status naming the file and the problem.
#ifndef RGMT_COMMON_NN_WEIGHTS_IO_H_
#define RGMT_COMMON_NN_WEIGHTS_IO_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "common/nn/params.h"
#include "common/util/status.h"
#include "proto/config.pb.h"

namespace rgmt::nn {

inline constexpr uint32_t kWeightsFormatVersion = 1;

// One named float32 vector and the tensors it holds (empty for optimizer moments, which
// mirror the parameter block of the same network).
struct WeightsBlock {
  std::string name;  // "actor", "critic", "actor.adam.m", ...
  std::vector<TensorSpec> tensors;
  Eigen::VectorXf data;
};

struct WeightsFile {
  config::PolicyConfig config;  // defaults applied
  std::vector<std::pair<std::string, std::variant<int64_t, double>>> scalars;
  std::vector<WeightsBlock> blocks;

  // The block called `name`, or nullptr.
  const WeightsBlock* FindBlock(const std::string& name) const;
  // The scalar called `key` if it is there with that type.
  std::optional<int64_t> GetInt(const std::string& key) const;
  std::optional<double> GetDouble(const std::string& key) const;
  // Sets (adds or replaces) a scalar.
  void SetInt(const std::string& key, int64_t value);
  void SetDouble(const std::string& key, double value);
};

// The file's bytes. CHECK-fails on a tensor outside its block.
std::string EncodeWeights(const WeightsFile& file);
// Parses bytes read from `source` (named in errors): kDataLoss for a truncated or corrupted
// file, kInvalidArgument for another format or version.
StatusOr<WeightsFile> DecodeWeights(std::string_view bytes, const std::string& source);

// Atomic write (temp file, fsync, rename) / read of a weights file.
Status WriteWeightsFile(const std::string& path, const WeightsFile& file);
StatusOr<WeightsFile> ReadWeightsFile(const std::string& path);

// CRC-32 (IEEE 802.3, as zlib.crc32) of `bytes`.
uint32_t Crc32(std::string_view bytes);

}  // namespace rgmt::nn

#endif  // RGMT_COMMON_NN_WEIGHTS_IO_H_
