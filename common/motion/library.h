// Motion library files: a framed, checksummed binary MotionLibrary (proto/motion.proto).
// On disk (little-endian):
//   "RGMTMLIB" (8 bytes) | format version u32 | payload size u64 | payload CRC-32 u32 |
//   payload = serialized MotionLibrary
// Reads check every layer (magic, version, size, checksum, parse, array shapes) so a
// truncated or corrupted file is refused with a message naming it, never half-used.
#ifndef RGMT_COMMON_MOTION_LIBRARY_H_
#define RGMT_COMMON_MOTION_LIBRARY_H_

#include <string>
#include <string_view>
#include <vector>

#include "common/util/status.h"
#include "proto/config.pb.h"
#include "proto/motion.pb.h"

namespace rgmt::motion {

inline constexpr char kLibraryMagic[8] = {'R', 'G', 'M', 'T', 'M', 'L', 'I', 'B'};
inline constexpr uint32_t kLibraryFormatVersion = 1;  // the file framing
inline constexpr int kSchemaVersion = 1;              // MotionLibrary.schema_version
inline constexpr const char* kLibraryExtension = ".motionlib";

// An empty library for this build: schema version, joint and tracked body names, max_clip_s.
MotionLibrary NewLibrary(double max_clip_s);

// Appends `motion` to `library`; kInvalidArgument if its name is already taken
// ("library already holds a motion named 'walk'").
Status AddMotion(Motion motion, MotionLibrary* library);

// Checks a library against this build: schema version, joint and body names, and for every
// motion fps > 0, num_frames >= 1, each array's size (num_frames x width) and clips that
// cover every frame in order. kDataLoss naming `filename` and the motion:
//   "lib.motionlib: motion 'walk': root_pos has 30 values, expected 33 (11 frames x 3)".
Status ValidateLibrary(const MotionLibrary& library, const std::string& filename);

// The framed file bytes of `library`.
std::string SerializeLibrary(const MotionLibrary& library);

// Parses framed bytes (messages name `filename`): kDataLoss for a bad magic, size, checksum
// or payload, kFailedPrecondition for an unsupported version; then ValidateLibrary.
StatusOr<MotionLibrary> ParseLibrary(std::string_view bytes, const std::string& filename);

// ParseLibrary of the file at `path` (kNotFound if missing).
StatusOr<MotionLibrary> ReadLibrary(const std::string& path);

// Validates and writes `library` to `path` atomically (temp file, fsync, rename): on any
// error `path` is left as it was.
Status WriteLibrary(const std::string& path, const MotionLibrary& library);

// The CRC-32 (IEEE 802.3, as zlib's crc32) of `bytes`.
uint32_t Crc32(std::string_view bytes);

// The shipped motion CSVs (AssetsDir()/motions/*.csv), sorted by name.
std::vector<std::string> ShippedMotionFiles();

// The motions a run uses: every file of config.library merged (names must stay unique), or
// when config.library is empty the shipped CSVs imported in memory at config.fps with the
// source tag "synthetic". Errors name the file.
StatusOr<MotionLibrary> LoadConfiguredLibrary(const config::MotionConfig& config);

}  // namespace rgmt::motion

#endif  // RGMT_COMMON_MOTION_LIBRARY_H_
