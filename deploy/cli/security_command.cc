// `rgmt security init DIR` and `rgmt security verify DIR`: the run's certificates for
// DDS-Security (common/bus/security.h, docs/security.md).
#include <iostream>

#include "common/bus/make_bus.h"
#include "common/bus/security.h"
#include "common/util/flags.h"
#include "deploy/cli/commands.h"

namespace rgmt::deploy {
namespace {

void PrintHelp(std::ostream& out) {
  out << "usage: rgmt security init|verify DIR [FLAGS...]\n\n"
         "DDS-Security for a run's bus (docs/security.md).\n\n"
         "  init DIR    make a CA, one certificate per role (coordinator, learner, actor,\n"
         "              deploy), and the signed governance and permissions documents\n"
         "  verify DIR  check that every certificate and document verifies against DIR/ca.pem\n\n"
         "Then `--set runtime.security.dir=DIR` (or RGMT_SECURITY_DIR=DIR) secures every process\n"
         "of the run, and rgmt deploy / stream. DIR.ca.key (beside DIR) signs and no process\n"
         "needs it: keep it off the cluster. DIR/<role>/ alone secures that role (hand a node\n"
         "only the folders of the roles it runs).\n";
}

int Init(const std::vector<std::string>& args) {
  std::vector<std::string> dirs;
  int64_t days = 365;
  bool force = false;
  std::string organization = "rgmt";
  FlagParser flags(
      "rgmt security init DIR [--days N] [--force]",
      "Makes DIR: the run's CA (ca.pem; its key as DIR.ca.key beside DIR, 0600), DIR/<role>/\n"
      "with cert.pem and key.pem for the roles coordinator, learner, actor and deploy and\n"
      "copies of ca.pem, governance.p7s and permissions.p7s (S/MIME signed by the CA; DIR/*.xml\n"
      "to read), so that a role's folder alone secures it. Each role may publish only its own\n"
      "topics. Written beside DIR and renamed into place: an error leaves nothing.");
  flags.SetPositionals("DIR", &dirs, "the folder to make", 1);
  flags.AddInt("days", &days, "validity of the certificates and permission grants, from now");
  flags.AddBool("force", &force, "replace DIR if it exists and is not empty");
  flags.AddString("organization", &organization, "O= of every certificate subject");
  std::string run_id, run_nonce;
  flags.AddString("run-id", &run_id,
                  "grant only this run's topics (the config's run_id); default: any run");
  flags.AddString("run-nonce", &run_nonce,
                  "with --run-id: the run's runtime.run_nonce (default: drawn here)");
  if (auto rc = ParseOrExit(flags, args, "security init")) return *rc;
  if (dirs.size() != 1) {
    std::cerr << "rgmt security init: one DIR, got " << dirs.size() << "\n";
    return kExitBadInput;
  }
  bus::SecurityInitOptions o;
  o.valid_days = days > 100000 ? 100000 : static_cast<int>(days);
  o.force = force;
  o.organization = organization;
  if (run_id.empty() && !run_nonce.empty()) {
    std::cerr << "rgmt security init: --run-nonce goes with --run-id\n";
    return kExitBadInput;
  }
  if (!run_id.empty()) {
    if (run_id.find_first_of("/* .") != std::string::npos ||
        run_nonce.find_first_of("/* .") != std::string::npos) {
      std::cerr << "rgmt security init: --run-id and --run-nonce may not hold '/', '*', ' ' or "
                   "'.'\n";
      return kExitBadInput;
    }
    o.bus_run_id = run_id + "." + (run_nonce.empty() ? bus::NewRunNonce() : run_nonce);
  }
  if (organization.empty()) {
    std::cerr << "rgmt security init: --organization must not be empty\n";
    return kExitBadInput;
  }
  if (Status s = bus::InitSecurityDir(dirs[0], o); !s.ok()) {
    std::cerr << "rgmt security init: " << s.message() << "\n";
    return ExitCodeFor(s);
  }
  if (Status s = bus::VerifySecurityDir(dirs[0]); !s.ok()) {
    std::cerr << "rgmt security init: made " << dirs[0]
              << " but it does not verify: " << s.message() << "\n";
    return kExitFailure;
  }
  std::cout << "security: " << dirs[0] << ": a CA, " << bus::SecurityRoles().size()
            << " role certificates (coordinator, learner, actor, deploy), governance and "
               "permissions, valid "
            << o.valid_days << " days\n"
            << "  CA key (needed by no process; keep it off the cluster): "
            << bus::CaKeyPath(dirs[0]) << "\n"
            << (o.bus_run_id.empty()
                    ? std::string("  grants: any run of this CA (rgmt/*/...)\n")
                    : "  grants: run " + o.bus_run_id + " only (rgmt train adopts its nonce)\n")
            << "  train with: --set runtime.security.dir=" << dirs[0] << "\n";
  return kExitOk;
}

int Verify(const std::vector<std::string>& args) {
  std::vector<std::string> dirs;
  FlagParser flags(
      "rgmt security verify DIR",
      "Checks DIR as a participant would: each role's certificate against DIR/ca.pem and its key,\n"
      "governance.p7s and permissions.p7s against the CA. Exit 2 naming the first file that "
      "fails.");
  flags.SetPositionals("DIR", &dirs, "a folder made by rgmt security init", 1);
  if (auto rc = ParseOrExit(flags, args, "security verify")) return *rc;
  if (dirs.size() != 1) {
    std::cerr << "rgmt security verify: one DIR, got " << dirs.size() << "\n";
    return kExitBadInput;
  }
  if (Status s = bus::VerifySecurityDir(dirs[0]); !s.ok()) {
    std::cerr << "rgmt security verify: " << s.message() << "\n";
    return ExitCodeFor(s);
  }
  std::cout << "security: " << dirs[0] << ": ok\n";
  return kExitOk;
}

}  // namespace

int SecurityMain(const std::vector<std::string>& args) {
  if (args.empty()) {
    PrintHelp(std::cerr);
    return kExitBadInput;
  }
  const std::string& sub = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (sub == "--help" || sub == "-h" || sub == "help") {
    PrintHelp(std::cout);
    return kExitOk;
  }
  if (sub == "init") return Init(rest);
  if (sub == "verify") return Verify(rest);
  std::cerr << "rgmt security: unknown subcommand '" << sub << "' (see rgmt security --help)\n";
  return kExitBadInput;
}

}  // namespace rgmt::deploy
