// DDS-Security for a run's bus (docs/security.md): the files `rgmt security init DIR` makes,
// and where a process of a role finds its own.
//
//   DIR.ca.key (beside DIR, 0600) the CA's private key: it signs, no process needs it
//   DIR/ca.pem                    the run's CA (identity and permissions CA), EC P-256
//   DIR/governance.xml, .p7s      what is protected (S/MIME signed by the CA)
//   DIR/permissions.xml, .p7s     what each role may publish and subscribe (signed)
//   DIR/<role>/cert.pem, key.pem  one certificate per role, signed by the CA, and copies of
//                                 ca.pem, governance.p7s, permissions.p7s: a role's folder
//                                 alone is what a machine that runs only that role needs
//
// Roles: coordinator, learner, actor, deploy (rgmt deploy and rgmt stream). Governance (as
// ROS 2's SROS2 default, less whole-message signing, see security.cc): unauthenticated
// participants refused, discovery, liveliness and every topic's data and metadata (each
// submessage) encrypted and signed, read and write access control on every topic. Permissions: each role publishes only its own topics (an actor
// cannot publish weights; only the learner can), run roles subscribe to the run's topics.
#ifndef RGMT_COMMON_BUS_SECURITY_H_
#define RGMT_COMMON_BUS_SECURITY_H_

#include <string>
#include <vector>

#include "common/bus/topics.h"  // RolePublishTopics: the permissions' source
#include "common/util/status.h"

namespace rgmt::bus {

// The roles, in the order their certificates are made (and of bus::RoleBit).
const std::vector<std::string>& SecurityRoles();

struct SecurityInitOptions {
  int valid_days = 365;               // certificates and permission grants, from the start
  int start_days = 0;                 // the start, in days from now (< 0: in the past)
  std::string organization = "rgmt";  // O= of every subject
  bool force = false;                 // replace a DIR that exists and is not empty
  // The run the grants name ("<run_id>.<nonce>", bus::BusRunId): each role may use only that
  // run's topics (rgmt/<run>/...), and DIR/<role>/run.txt says which. Empty: grants for any
  // run of this CA (rgmt/*/...). The deploy role's grant is always rgmt/*/mocap.
  std::string bus_run_id;
};

// The run a folder (or a role's folder) is for: the contents of its run.txt, or "" when it
// grants any run. kDataLoss when run.txt is unreadable or not one line.
StatusOr<std::string> SecurityRunOf(const std::string& dir);

// Makes DIR (see above) with a fresh CA. Written beside DIR and renamed into place: on any
// error nothing is left. kAlreadyExists if DIR has files and !force; kInvalidArgument for
// valid_days < 1; kInternal if OpenSSL fails (its error named).
Status InitSecurityDir(const std::string& dir, const SecurityInitOptions& options);

// The absolute paths a participant of `role` loads from DIR.
struct SecurityFiles {
  std::string identity_ca;  // DIR/ca.pem (identity and permissions CA)
  std::string certificate;  // DIR/<role>/cert.pem
  std::string private_key;  // DIR/<role>/key.pem
  std::string governance;   // DIR/governance.p7s
  std::string permissions;  // DIR/permissions.p7s
};

// DIR's CA key: DIR.ca.key beside it.
std::string CaKeyPath(const std::string& dir);

// The files of `role` in DIR/<role>/, or in DIR itself when DIR is a role's folder (it holds
// cert.pem). kInvalidArgument for an unknown role; kNotFound naming the first missing file
// ("run `rgmt security init DIR`").
StatusOr<SecurityFiles> FindSecurityFiles(const std::string& dir, const std::string& role);

// Checks DIR as a participant would, without DDS: each role's certificate verifies against
// its ca.pem, matches its key and names its role, and governance.p7s / permissions.p7s (the
// role's and DIR's own) verify against the CA; a role's folder alone, that role.
// kInvalidArgument naming the file that does not.
Status VerifySecurityDir(const std::string& dir);
// DIR/ca.pem's subject as Fast DDS's PKI-DH announces it ("/O=rgmt/CN=rgmt run CA 1a2b3c4d",
// the dds.ca.sn of every identity token of this folder's participants).
StatusOr<std::string> IdentityCaSubject(const std::string& dir);
// The same for one role's files (what a secured DdsBus checks before Fast DDS sees them).
Status VerifySecurityRole(const std::string& dir, const std::string& role);

}  // namespace rgmt::bus

#endif  // RGMT_COMMON_BUS_SECURITY_H_
