// `rgmt config show|check`: print the effective run config, or check a config file.
#include <iostream>

#include "common/config/config.h"
#include "common/util/flags.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {
namespace {

int ConfigShow(const std::vector<std::string>& args) {
  std::string config_path;
  std::vector<std::string> sets;
  FlagParser flags("rgmt config show [--config FILE] [--set path=value]...",
                   "Prints the effective run config (defaults, then FILE, then each --set) in\n"
                   "text format with every field, defaults included.");
  flags.AddString("config", &config_path, "run config (text format); empty = embedded defaults");
  flags.AddRepeated("set", &sets, "override one field, e.g. --set ppo.gamma=0.98");
  if (auto rc = ParseOrExit(flags, args, "config show")) return *rc;
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, sets);
  if (!cfg.ok()) {
    std::cerr << "rgmt config show: " << cfg.status().message() << "\n";
    return kExitBadInput;
  }
  std::cout << config::ToText(*cfg);
  return kExitOk;
}

int ConfigCheck(const std::vector<std::string>& args) {
  std::vector<std::string> files;
  std::vector<std::string> sets;
  FlagParser flags("rgmt config check FILE... [--set path=value]...",
                   "Checks run config files: parse, bounds and cross-field rules. Prints every\n"
                   "problem as FILE:LINE: field (value) must be ...; exits 2 if any.");
  flags.SetPositionals("FILE", &files, "run config files (text format)", 1);
  flags.AddRepeated("set", &sets, "override one field before checking");
  if (auto rc = ParseOrExit(flags, args, "config check")) return *rc;
  int rc = kExitOk;
  for (const std::string& f : files) {
    StatusOr<config::RunConfig> cfg = config::LoadRunConfig(f, sets);
    if (!cfg.ok()) {
      std::cerr << cfg.status().message() << "\n";
      rc = kExitBadInput;
    } else {
      std::cout << f << ": ok\n";
    }
  }
  return rc;
}

}  // namespace

int ConfigMain(const std::vector<std::string>& args) {
  const std::string usage =
      "usage: rgmt config show|check ...\n\n"
      "  show   print the effective run config with every default\n"
      "  check  validate run config files\n";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    (args.empty() ? std::cerr : std::cout) << usage;
    return args.empty() ? kExitBadInput : kExitOk;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "show") return ConfigShow(rest);
  if (args[0] == "check") return ConfigCheck(rest);
  std::cerr << "rgmt config: unknown subcommand '" << args[0] << "'\n" << usage;
  return kExitBadInput;
}

}  // namespace rgmt::deploy
