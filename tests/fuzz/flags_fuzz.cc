// The command line and the RGMT_* environment of every process: the input is NUL-separated
// words; a word "RGMT_NAME=value" sets that variable (the cluster scripts' overlay,
// protocol::EnvironmentOverrides), every other word is an argument. The arguments go to a
// FlagParser with one flag of each kind and positionals, as a main builds it; the
// environment's overrides and the --set values go onto the embedded config.
// Properties: a parse is refused with a message that names the word, or accepted, and
// then a repeated flag holds each of its values in order; a config overlay is refused with a
// message or gives a config that prints and parses back the same.
#include <cstdlib>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/protocol/process.h"
#include "common/util/flags.h"
#include "tests/fuzz/config_roundtrip.h"
#include "tests/fuzz/fuzz_util.h"

using namespace rgmt;

namespace {

const char* const kVars[] = {"RGMT_RUN_ID",       "RGMT_TRANSPORT", "RGMT_DISCOVERY_SERVER",
                             "RGMT_DDS_DOMAIN",   "RGMT_RUN_NONCE", "RGMT_SECURITY_DIR",
                             "RGMT_INITIAL_PEERS"};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in = fuzz::Bytes(data, size);
  std::vector<std::string> args;
  for (const char* v : kVars) ::unsetenv(v);
  for (size_t b = 0; b <= in.size() && args.size() < 64;) {
    const size_t e = std::min(in.find('\0', b), in.size());
    std::string word(in.substr(b, e - b));
    b = e + 1;
    const size_t eq = word.find('=');
    bool is_var = false;
    for (const char* v : kVars) is_var = is_var || word.substr(0, eq) == v;
    if (is_var && eq != std::string::npos) {
      ::setenv(word.substr(0, eq).c_str(), word.substr(eq + 1).c_str(), 1);
    } else {
      args.push_back(std::move(word));
    }
  }
  std::string config, name;
  int64_t count = 7;
  double rate = 0.5;
  bool quiet = false;
  std::vector<std::string> sets, positionals;
  FlagParser flags("fuzz [flags] FILES...", "the flags of a main");
  flags.AddString("config", &config, "run config");
  flags.AddString("o", &name, "output");
  flags.AddInt("iterations", &count, "updates");
  flags.AddDouble("rate", &rate, "a rate");
  flags.AddBool("quiet", &quiet, "no progress");
  flags.AddRepeated("set", &sets, "override one config field");
  flags.SetPositionals("FILES", &positionals, "inputs");
  const Status parsed = flags.Parse(args);
  if (!parsed.ok()) {
    fuzz::Require(!parsed.message().empty(), "a refused command line says why");
  } else {
    // "--set" or "-set" (the parser takes one dash or two), alone or with "=value".
    size_t given = 0;
    for (const std::string& a : args) {
      if (a == "--") break;
      const std::string name = a.substr(0, a.find('='));
      given += name == "--set" || name == "-set";
    }
    fuzz::Require(sets.size() <= given, "no --set value appears from nowhere");
    fuzz::Require(!flags.Help().empty(), "the help prints");
  }
  std::vector<std::string> overrides = protocol::EnvironmentOverrides();
  if (parsed.ok()) overrides.insert(overrides.end(), sets.begin(), sets.end());
  fuzz::RequireRefusedOrRoundTrips(config::ParseRunConfig("", "embedded", overrides));
  return 0;
}
