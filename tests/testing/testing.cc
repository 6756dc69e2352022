#include "tests/testing/testing.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

namespace rgmt::testing {

std::string SharedMotionsDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("RGMT_SHARED_MOTIONS"); env && *env) {
    return fs::exists(env) ? env : "";
  }
  const fs::path dir = fs::path(RGMT_TEST_SOURCE_DIR).parent_path() / "shared" / "motions" / "g1";
  return fs::exists(dir) ? dir.string() : "";
}

TempDir::TempDir() {
  namespace fs = std::filesystem;
  const char* base = std::getenv("TEST_TMPDIR");
  std::random_device rd;
  const fs::path root = base && *base ? fs::path(base) : fs::temp_directory_path();
  path_ = (root / ("rgmt_test_" + std::to_string(::getpid()) + "_" + std::to_string(rd()))).string();
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string BinPath(const std::string& name) { return std::string(RGMT_BIN_DIR) + "/" + name; }

}  // namespace rgmt::testing
