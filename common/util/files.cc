#include "common/util/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace rgmt {

StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (!std::filesystem::exists(path)) return NotFoundError(path + ": no such file");
    return InternalError(path + ": cannot open: " + std::strerror(errno));
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) return InternalError(path + ": read error");
  return buf.str();
}

namespace {
// A write error: kResourceExhausted when the disk (or the file size limit) is full.
Status WriteError(const std::string& what, int err) {
  const std::string m = what + std::strerror(err);
  return err == ENOSPC || err == EDQUOT || err == EFBIG ? ResourceExhaustedError(m)
                                                        : InternalError(m);
}
}  // namespace

Status WriteFileAtomic(const std::string& path, std::string_view bytes) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::random_device rd;
  std::string tmp_name = ".";  // appended piecewise: GCC 12 warns (-Wrestrict) on "." + ...
  tmp_name += target.filename().string();
  tmp_name += ".tmp";
  tmp_name += std::to_string(rd() % 1000000);
  const std::string tmp = (dir / tmp_name).string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return InternalError(path + ": cannot create temp file: " + std::strerror(errno));
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      return WriteError(path + ": write failed (the file is as it was): ", err);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return WriteError(path + ": fsync/close failed (the file is as it was): ", err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    return InternalError(path + ": rename failed: " + err);
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return OkStatus();
}

StatusOr<int> RemoveStaleTempFiles(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  int removed = 0;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t tmp = name.rfind(".tmp");
    if (name.size() < 2 || name[0] != '.' || tmp == std::string::npos || tmp + 4 == name.size() ||
        tmp < 2)
      continue;
    if (name.find_first_not_of("0123456789", tmp + 4) != std::string::npos) continue;
    if (fs::remove(it->path(), ec)) ++removed;
    if (ec) break;
  }
  if (ec) return InternalError(dir + ": cannot clear stale temp files: " + ec.message());
  return removed;
}

Status MakeDirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) return InternalError(path + ": cannot create folder: " + ec.message());
  return OkStatus();
}

std::string AssetsDir() {
  if (const char* env = std::getenv("RGMT_ASSETS_DIR"); env && *env) return env;
#ifdef RGMT_SOURCE_ASSETS_DIR
  // Non-throwing: a checkout this user may not read (another user's) is no source tree.
  std::error_code ec;
  if (std::filesystem::exists(RGMT_SOURCE_ASSETS_DIR, ec)) return RGMT_SOURCE_ASSETS_DIR;
#endif
#ifdef RGMT_INSTALL_ASSETS_DIR
  return RGMT_INSTALL_ASSETS_DIR;
#else
  return "common/assets";
#endif
}

std::string AssetPath(const std::string& relative) { return AssetsDir() + "/" + relative; }

}  // namespace rgmt
