// File helpers: whole-file reads and crash-safe writes.
#ifndef RGMT_COMMON_UTIL_FILES_H_
#define RGMT_COMMON_UTIL_FILES_H_

#include <string>
#include <string_view>

#include "common/util/status.h"

namespace rgmt {

// Returns the bytes of `path`; kNotFound if it does not exist, kInternal on a read error.
StatusOr<std::string> ReadFile(const std::string& path);

// Writes `bytes` to `path` atomically: a temp file in the same folder, fsync, rename, fsync
// of the folder. On any failure the temp file is removed and `path` is left as it was.
Status WriteFileAtomic(const std::string& path, std::string_view bytes);

// Removes the temp files WriteFileAtomic left in folder `dir` when its process was killed
// mid-write (".<name>.tmp<digits>"); for a folder only this process writes. Returns how many.
StatusOr<int> RemoveStaleTempFiles(const std::string& dir);

// Creates `path` and its parents if missing (like mkdir -p).
Status MakeDirs(const std::string& path);

// Returns the folder holding the shipped assets (G1 model, motions): $RGMT_ASSETS_DIR if set,
// else the source tree's common/assets when it exists, else the install prefix's.
std::string AssetsDir();

// Returns AssetsDir() + "/" + relative.
std::string AssetPath(const std::string& relative);

}  // namespace rgmt

#endif  // RGMT_COMMON_UTIL_FILES_H_
