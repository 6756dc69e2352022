// Test-only helpers shared by every test target.
#ifndef RGMT_TESTS_TESTING_TESTING_H_
#define RGMT_TESTS_TESTING_TESTING_H_

#include <string>
#include <utility>

namespace rgmt::testing {

// The workplace's shared motions (../shared/motions/g1 beside the checkout), or "" when
// absent: tests that use them must also pass without them by testing shipped data instead.
std::string SharedMotionsDir();

// A fresh empty folder under the test temp dir, removed when the returned object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  // path() + "/" + name.
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Writes `text` to `path` (plain, non-atomic: test fixtures only).
void WriteText(const std::string& path, const std::string& text);

// Runs `command` in sh with stderr folded into stdout; returns its exit status (-1 when it
// did not exit normally) and its output.
std::pair<int, std::string> RunCommand(const std::string& command);

// Path of a built executable in build/bin (e.g. "rgmt").
std::string BinPath(const std::string& name);

}  // namespace rgmt::testing

#endif  // RGMT_TESTS_TESTING_TESTING_H_
