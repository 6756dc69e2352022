#include "common/motion/library.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "common/motion/import.h"
#include "common/sim/model.h"
#include "common/util/files.h"

namespace rgmt::motion {
namespace {

constexpr size_t kHeaderSize = 8 + 4 + 8 + 4;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

template <typename T>
void PutLe(T v, std::string* out) {
  for (size_t k = 0; k < sizeof(T); ++k) out->push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}

template <typename T>
T GetLe(const char* p) {
  T v = 0;
  for (size_t k = 0; k < sizeof(T); ++k)
    v |= static_cast<T>(static_cast<unsigned char>(p[k])) << (8 * k);
  return v;
}

// CRC-32 lookup tables for slicing-by-8: t[0] is the classic byte table, t[k][i] the CRC of
// byte i followed by k zero bytes.
using CrcTables = std::array<std::array<uint32_t, 256>, 8>;

CrcTables MakeCrcTables() {
  CrcTables t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][i] = c;
  }
  for (uint32_t i = 0; i < 256; ++i) {
    for (int k = 1; k < 8; ++k) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xff];
  }
  return t;
}

Status CheckSize(const std::string& where, const char* field, int size, int frames, int width) {
  if (static_cast<int64_t>(size) != static_cast<int64_t>(frames) * width) {
    return DataLossError(where + field + " has " + std::to_string(size) + " values, expected " +
                         std::to_string(static_cast<int64_t>(frames) * width) + " (" +
                         std::to_string(frames) + " frames x " + std::to_string(width) + ")");
  }
  return OkStatus();
}

Status ValidateMotion(const Motion& m, const std::string& where) {
  if (m.name().empty()) return DataLossError(where + "has no name");
  if (!(m.fps() > 0) || !std::isfinite(m.fps())) {
    return DataLossError(where + "fps (" + Num(m.fps()) + ") must be > 0");
  }
  const int n = m.num_frames();
  if (n < 1) return DataLossError(where + "num_frames (" + std::to_string(n) + ") must be >= 1");
  constexpr int J = sim::kNumJoints;
  constexpr int B = sim::kNumTracked;
  RGMT_RETURN_IF_ERROR(CheckSize(where, "root_pos", m.root_pos_size(), n, 3));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "root_quat", m.root_quat_size(), n, 4));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "joint_pos", m.joint_pos_size(), n, J));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "root_lin_vel", m.root_lin_vel_size(), n, 3));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "root_ang_vel", m.root_ang_vel_size(), n, 3));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "joint_vel", m.joint_vel_size(), n, J));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "body_pos", m.body_pos_size(), n, 3 * B));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "body_quat", m.body_quat_size(), n, 4 * B));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "body_lin_vel", m.body_lin_vel_size(), n, 3 * B));
  RGMT_RETURN_IF_ERROR(CheckSize(where, "body_ang_vel", m.body_ang_vel_size(), n, 3 * B));
  int next = 0;
  for (int c = 0; c < m.clips_size(); ++c) {
    const Clip& clip = m.clips(c);
    if (clip.start_frame() != next || clip.num_frames() < 1 ||
        clip.num_frames() > n - clip.start_frame()) {
      return DataLossError(where + "clip " + std::to_string(c) + " (start " +
                           std::to_string(clip.start_frame()) + ", " +
                           std::to_string(clip.num_frames()) + " frames) must start at frame " +
                           std::to_string(next) + " and end by frame " + std::to_string(n));
    }
    next += clip.num_frames();
  }
  if (next != n) {
    return DataLossError(where + "clips cover " + std::to_string(next) + " of " +
                         std::to_string(n) + " frames");
  }
  return OkStatus();
}

}  // namespace

uint32_t Crc32(std::string_view bytes) {
  static const CrcTables t = MakeCrcTables();
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t n = bytes.size();
  uint32_t c = 0xFFFFFFFFu;
  for (; n >= 8; p += 8, n -= 8) {
    const uint32_t lo = c ^ (p[0] | p[1] << 8 | p[2] << 16 | static_cast<uint32_t>(p[3]) << 24);
    c = t[7][lo & 0xff] ^ t[6][(lo >> 8) & 0xff] ^ t[5][(lo >> 16) & 0xff] ^ t[4][lo >> 24] ^
        t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
  }
  for (; n > 0; ++p, --n) c = t[0][(c ^ *p) & 0xff] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

MotionLibrary NewLibrary(double max_clip_s) {
  MotionLibrary lib;
  lib.set_schema_version(kSchemaVersion);
  for (const char* name : sim::kJointNames) lib.add_joint_names(name);
  for (const char* name : sim::kTrackedBodies) lib.add_body_names(name);
  lib.set_max_clip_s(max_clip_s);
  return lib;
}

Status AddMotion(Motion motion, MotionLibrary* library) {
  for (const Motion& m : library->motions()) {
    if (m.name() == motion.name()) {
      return InvalidArgumentError("library already holds a motion named '" + motion.name() + "'");
    }
  }
  *library->add_motions() = std::move(motion);
  return OkStatus();
}

Status ValidateLibrary(const MotionLibrary& library, const std::string& filename) {
  const std::string where = filename + ": ";
  if (library.schema_version() != kSchemaVersion) {
    return FailedPreconditionError(
        where + "schema version " + std::to_string(library.schema_version()) +
        " is not the supported " + std::to_string(kSchemaVersion) + " (re-import the motions)");
  }
  if (library.joint_names_size() != sim::kNumJoints) {
    return DataLossError(where + "has " + std::to_string(library.joint_names_size()) +
                         " joint names, expected " + std::to_string(sim::kNumJoints));
  }
  for (int j = 0; j < sim::kNumJoints; ++j) {
    if (library.joint_names(j) != sim::kJointNames[j]) {
      return FailedPreconditionError(where + "joint " + std::to_string(j) + " is '" +
                                     library.joint_names(j) + "', this build expects '" +
                                     sim::kJointNames[j] + "' (re-import the motions)");
    }
  }
  if (library.body_names_size() != sim::kNumTracked) {
    return FailedPreconditionError(where + "has " + std::to_string(library.body_names_size()) +
                                   " tracked bodies, this build expects " +
                                   std::to_string(sim::kNumTracked) + " (re-import the motions)");
  }
  for (int b = 0; b < sim::kNumTracked; ++b) {
    if (library.body_names(b) != sim::kTrackedBodies[b]) {
      return FailedPreconditionError(where + "tracked body " + std::to_string(b) + " is '" +
                                     library.body_names(b) + "', this build expects '" +
                                     sim::kTrackedBodies[b] + "' (re-import the motions)");
    }
  }
  for (int i = 0; i < library.motions_size(); ++i) {
    const Motion& m = library.motions(i);
    RGMT_RETURN_IF_ERROR(
        ValidateMotion(m, where + "motion " + std::to_string(i) + " '" + m.name() + "': "));
    for (int k = 0; k < i; ++k) {
      if (library.motions(k).name() == m.name()) {
        return DataLossError(where + "motion name '" + m.name() + "' appears twice");
      }
    }
  }
  return OkStatus();
}

std::string SerializeLibrary(const MotionLibrary& library) {
  std::string payload;
  RGMT_CHECK(library.SerializeToString(&payload)) << "MotionLibrary serialization failed";
  std::string out(kLibraryMagic, sizeof(kLibraryMagic));
  out.reserve(kHeaderSize + payload.size());
  PutLe<uint32_t>(kLibraryFormatVersion, &out);
  PutLe<uint64_t>(payload.size(), &out);
  PutLe<uint32_t>(Crc32(payload), &out);
  out += payload;
  return out;
}

StatusOr<MotionLibrary> ParseLibrary(std::string_view bytes, const std::string& filename) {
  const std::string where = filename + ": ";
  if (bytes.size() < sizeof(kLibraryMagic) ||
      std::memcmp(bytes.data(), kLibraryMagic, sizeof(kLibraryMagic)) != 0) {
    return DataLossError(where + "not a motion library (no RGMTMLIB magic at the start)");
  }
  if (bytes.size() < kHeaderSize) {
    return DataLossError(where + "truncated: " + std::to_string(bytes.size()) +
                         " bytes, shorter than the " + std::to_string(kHeaderSize) +
                         "-byte header");
  }
  const uint32_t version = GetLe<uint32_t>(bytes.data() + 8);
  if (version != kLibraryFormatVersion) {
    return FailedPreconditionError(where + "format version " + std::to_string(version) +
                                   " is not supported (this build reads " +
                                   std::to_string(kLibraryFormatVersion) + ")");
  }
  const uint64_t size = GetLe<uint64_t>(bytes.data() + 12);
  const uint32_t crc = GetLe<uint32_t>(bytes.data() + 20);
  const uint64_t have = bytes.size() - kHeaderSize;
  if (have != size) {
    return DataLossError(where + (have < size ? "truncated" : "trailing bytes") + ": header says " +
                         std::to_string(size) + " payload bytes, file has " + std::to_string(have));
  }
  const std::string_view payload = bytes.substr(kHeaderSize);
  if (Crc32(payload) != crc) return DataLossError(where + "checksum mismatch (file corrupted)");
  MotionLibrary library;
  if (!library.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    return DataLossError(where + "payload is not a valid MotionLibrary message");
  }
  RGMT_RETURN_IF_ERROR(ValidateLibrary(library, filename));
  return library;
}

StatusOr<MotionLibrary> ReadLibrary(const std::string& path) {
  RGMT_ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  return ParseLibrary(bytes, path);
}

Status WriteLibrary(const std::string& path, const MotionLibrary& library) {
  RGMT_RETURN_IF_ERROR(ValidateLibrary(library, path));
  return WriteFileAtomic(path, SerializeLibrary(library));
}

std::vector<std::string> ShippedMotionFiles() {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(AssetPath("motions"), ec)) {
    if (e.is_regular_file() && e.path().extension() == ".csv") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

StatusOr<MotionLibrary> LoadConfiguredLibrary(const config::MotionConfig& config) {
  MotionLibrary merged = NewLibrary(config.max_clip_s());
  if (config.library_size() == 0) {
    const std::vector<std::string> files = ShippedMotionFiles();
    if (files.empty()) return NotFoundError(AssetPath("motions") + ": no shipped motion CSVs");
    RGMT_ASSIGN_OR_RETURN(std::unique_ptr<Importer> importer, Importer::Create());
    const ImportOptions options = ImportOptions::FromConfig(config, 50.0, "synthetic");
    for (const std::string& f : files) {
      RGMT_ASSIGN_OR_RETURN(Motion m, importer->ImportCsvFile(f, options));
      RGMT_RETURN_IF_ERROR(AddMotion(std::move(m), &merged));
    }
    return merged;
  }
  for (const std::string& path : config.library()) {
    RGMT_ASSIGN_OR_RETURN(MotionLibrary lib, ReadLibrary(path));
    for (Motion& m : *lib.mutable_motions()) {
      if (m.fps() != config.fps()) {
        return FailedPreconditionError(path + ": motion '" + m.name() + "' is at " + Num(m.fps()) +
                                       " Hz, the run wants " + Num(config.fps()) +
                                       " Hz (re-import it)");
      }
      if (Status s = AddMotion(std::move(m), &merged); !s.ok()) return s.WithPrefix(path);
    }
  }
  return merged;
}

}  // namespace rgmt::motion
