#include "common/protocol/process.h"

#include <csignal>
#include <cstdlib>
#include <iostream>

#include "common/bus/make_bus.h"
#include "common/config/config.h"
#include "common/util/log.h"

namespace rgmt::protocol {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

}  // namespace

std::vector<std::string> EnvironmentOverrides() {
  std::vector<std::string> sets;
  const std::pair<const char*, const char*> vars[] = {
      {"RGMT_RUN_ID", "run_id"},
      {"RGMT_TRANSPORT", "runtime.bus.transport"},
      {"RGMT_DISCOVERY_SERVER", "runtime.bus.discovery_server"},
      {"RGMT_DDS_DOMAIN", "runtime.bus.dds_domain_id"},
      {"RGMT_RUN_NONCE", "runtime.run_nonce"},
      {"RGMT_SECURITY_DIR", "runtime.security.dir"},
      {"RGMT_INITIAL_PEERS", "runtime.bus.initial_peers"}};
  for (const auto& [var, path] : vars) {
    const char* v = std::getenv(var);
    if (v != nullptr && *v != '\0') sets.push_back(std::string(path) + "=" + v);
  }
  return sets;
}

int ExitCodeFor(const Status& s) {
  if (s.ok()) return 0;
  switch (s.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kNotFound:
    case StatusCode::kFailedPrecondition:
    case StatusCode::kDataLoss:
      return 2;
    case StatusCode::kResourceExhausted:
      return 3;
    case StatusCode::kDeadlineExceeded:
      return 4;
    case StatusCode::kAborted:
      return 5;
    default:
      return 1;
  }
}

int ProcessMain(const std::string& name, int argc, char** argv, FlagParser& flags,
                const ProcessBody& body) {
  std::signal(SIGXFSZ, SIG_IGN);  // a file size limit: the write fails (kResourceExhausted)
  std::string config_path;
  std::vector<std::string> sets;
  flags.AddString("config", &config_path,
                  "run config (text format); default: the embedded defaults");
  flags.AddRepeated("set", &sets,
                    "override one config field, e.g. --set runtime.envs_per_actor=32");
  const Status parsed = flags.Parse(std::vector<std::string>(argv + 1, argv + argc));
  if (!parsed.ok()) {
    std::cerr << name << ": " << parsed.message() << "\n";
    return 2;
  }
  if (flags.help_requested()) {
    std::cout << flags.Help();
    return 0;
  }
  std::vector<std::string> all = EnvironmentOverrides();
  all.insert(all.end(), sets.begin(), sets.end());
  StatusOr<config::RunConfig> cfg = config::LoadRunConfig(config_path, all);
  if (!cfg.ok()) {
    std::cerr << name << ": " << cfg.status().message() << "\n";
    return 2;
  }
  // The security role is the process's name: rgmt-actor -> actor (runtime.security.dir).
  const std::string role = name.rfind("rgmt-", 0) == 0 ? name.substr(5) : name;
  StatusOr<std::unique_ptr<bus::Bus>> bus = bus::MakeBus(cfg->runtime(), cfg->run_id(), role);
  if (!bus.ok()) {
    std::cerr << name << ": bus: " << bus.status().message() << "\n";
    return bus.status().code() == StatusCode::kInternal ? 1 : ExitCodeFor(bus.status());
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const Status s = body(*cfg, bus->get(), &g_stop);
  if (!s.ok()) std::cerr << name << ": " << s.message() << "\n";
  return ExitCodeFor(s);
}

}  // namespace rgmt::protocol
