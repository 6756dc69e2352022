// Small helpers shared by the benchmarks: --key=value flags and flushed output lines.
#ifndef RGMT_TESTS_BENCH_BENCH_UTIL_H_
#define RGMT_TESTS_BENCH_BENCH_UTIL_H_

#include <cstdio>
#include <map>
#include <string>

namespace rgmt::bench {

// "--key=value" (or "--key", meaning "1") arguments; others are ignored.
inline std::map<std::string, std::string> ParseFlags(int argc, char** argv) {
  std::map<std::string, std::string> flags;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) != 0) continue;
    const size_t eq = a.find('=');
    flags[a.substr(2, eq == std::string::npos ? std::string::npos : eq - 2)] =
        eq == std::string::npos ? "1" : a.substr(eq + 1);
  }
  return flags;
}

// Prints one line and flushes (output survives a killed benchmark).
inline void Say(const std::string& line) {
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

}  // namespace rgmt::bench

#endif  // RGMT_TESTS_BENCH_BENCH_UTIL_H_
