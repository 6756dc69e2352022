#include "tests/testing/testing.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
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
  path_ =
      (root / ("rgmt_test_" + std::to_string(::getpid()) + "_" + std::to_string(rd()))).string();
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

std::pair<int, std::string> RunCommand(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return {-1, "popen failed: " + command};
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), pipe)) out.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace rgmt::testing
