#include "common/bus/security.h"

#include <algorithm>

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <sstream>

#include "common/util/files.h"

namespace rgmt::bus {
namespace {

namespace fs = std::filesystem;

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
template <typename T, void (*Free)(T*)>
using Owned = std::unique_ptr<T, Deleter<T, Free>>;
using Key = Owned<EVP_PKEY, EVP_PKEY_free>;
using Cert = Owned<X509, X509_free>;
using Bio = Owned<BIO, BIO_free_all>;
using Pkcs7 = Owned<PKCS7, PKCS7_free>;
using Store = Owned<X509_STORE, X509_STORE_free>;
using StoreCtx = Owned<X509_STORE_CTX, X509_STORE_CTX_free>;
using Extension = Owned<X509_EXTENSION, X509_EXTENSION_free>;

// "what: <OpenSSL's last error>", and the error queue emptied.
Status SslError(const std::string& what) {
  std::string detail;
  while (const unsigned long e = ERR_get_error()) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    detail = buf;  // the last is the nearest to the call
  }
  return InternalError(what + (detail.empty() ? "" : ": " + detail));
}

// The CA key's name while the folder is built; InitSecurityDir moves it beside the folder.
constexpr char kCaKeyStaged[] = "ca.key.staged";

std::string BioText(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return std::string(data, n > 0 ? static_cast<size_t>(n) : 0);
}

StatusOr<Key> NewKey() {
  Key key(EVP_EC_gen("P-256"));
  if (!key) return SslError("EC P-256 key");
  return key;
}

// The subject as Fast DDS's PKI-DH prints it (RFC 2253, the order reversed: "CN=..,O=..");
// permission grants must name it exactly so.
std::string SubjectRfc2253(X509* cert) {
  Bio bio(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(bio.get(), X509_get_subject_name(cert), 0,
                     XN_FLAG_RFC2253 & ~ASN1_STRFLGS_ESC_MSB);
  return BioText(bio.get());
}

Status AddExtension(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  Extension ext(X509V3_EXT_conf_nid(nullptr, &ctx, nid, value));
  if (!ext || X509_add_ext(cert, ext.get(), -1) != 1)
    return SslError(std::string("extension ") + value);
  return OkStatus();
}

// A certificate for `key` with subject O=organization, OU=unit, CN=common_name, signed by
// (issuer, issuer_key), or self-signed when issuer is null (the CA).
StatusOr<Cert> NewCertificate(const std::string& common_name, const std::string& unit,
                              const SecurityInitOptions& o, EVP_PKEY* key, X509* issuer,
                              EVP_PKEY* issuer_key) {
  Cert cert(X509_new());
  if (!cert) return SslError("X509_new");
  unsigned char serial[16];
  if (RAND_bytes(serial, sizeof serial) != 1) return SslError("serial number");
  serial[0] &= 0x7f;  // positive
  Owned<BIGNUM, BN_free> bn(BN_bin2bn(serial, sizeof serial, nullptr));
  if (X509_set_version(cert.get(), 2) != 1 || !bn ||
      BN_to_ASN1_INTEGER(bn.get(), X509_get_serialNumber(cert.get())) == nullptr ||
      X509_time_adj_ex(X509_getm_notBefore(cert.get()), o.start_days, -3600, nullptr) == nullptr ||
      X509_time_adj_ex(X509_getm_notAfter(cert.get()), o.start_days + o.valid_days, 0, nullptr) ==
          nullptr ||
      X509_set_pubkey(cert.get(), key) != 1) {
    return SslError("certificate fields of '" + common_name + "'");
  }
  X509_NAME* name = X509_get_subject_name(cert.get());
  const auto text = [](const std::string& s) {
    return reinterpret_cast<const unsigned char*>(s.c_str());
  };
  if (X509_NAME_add_entry_by_txt(name, "O", MBSTRING_UTF8, text(o.organization), -1, -1, 0) != 1 ||
      X509_NAME_add_entry_by_txt(name, "OU", MBSTRING_UTF8, text(unit), -1, -1, 0) != 1 ||
      X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8, text(common_name), -1, -1, 0) != 1) {
    return SslError("subject of '" + common_name + "'");
  }
  const bool is_ca = issuer == nullptr;
  X509* signer = is_ca ? cert.get() : issuer;
  if (X509_set_issuer_name(cert.get(), X509_get_subject_name(signer)) != 1)
    return SslError("issuer name");
  RGMT_RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_basic_constraints,
                                    is_ca ? "critical,CA:TRUE" : "critical,CA:FALSE"));
  // The CA signs the governance and permissions documents too (S/MIME): digitalSignature.
  RGMT_RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_key_usage,
                                    is_ca ? "critical,keyCertSign,cRLSign,digitalSignature"
                                          : "critical,digitalSignature,keyAgreement"));
  RGMT_RETURN_IF_ERROR(AddExtension(cert.get(), signer, NID_subject_key_identifier, "hash"));
  if (!is_ca)
    RGMT_RETURN_IF_ERROR(
        AddExtension(cert.get(), signer, NID_authority_key_identifier, "keyid:always"));
  if (X509_sign(cert.get(), is_ca ? key : issuer_key, EVP_sha256()) <= 0)
    return SslError("signing '" + common_name + "'");
  return cert;
}

StatusOr<std::string> CertPem(X509* cert) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (PEM_write_bio_X509(bio.get(), cert) != 1) return SslError("PEM certificate");
  return BioText(bio.get());
}

StatusOr<std::string> KeyPem(EVP_PKEY* key) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (PEM_write_bio_PrivateKey(bio.get(), key, nullptr, nullptr, 0, nullptr, nullptr) != 1)
    return SslError("PEM key");
  return BioText(bio.get());
}

// `text` as S/MIME (multipart/signed, detached, text), signed by the CA: what Fast DDS's
// Access-Permissions plugin reads (SMIME_read_PKCS7 + PKCS7_verify against permissions_ca).
StatusOr<std::string> SmimeSign(const std::string& text, X509* ca, EVP_PKEY* ca_key) {
  constexpr int kFlags = PKCS7_TEXT | PKCS7_DETACHED;
  Bio in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  Pkcs7 p7(PKCS7_sign(ca, ca_key, nullptr, in.get(), kFlags));
  if (!p7) return SslError("S/MIME signature");
  Bio data(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  Bio out(BIO_new(BIO_s_mem()));
  if (SMIME_write_PKCS7(out.get(), p7.get(), data.get(), kFlags) != 1)
    return SslError("S/MIME output");
  return BioText(out.get());
}

// Local time, as Fast DDS's permissions parser reads it (std::get_time "%Y-%m-%dT%T", mktime).
std::string LocalTime(std::time_t t) {
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

constexpr char kDomains[] = "<domains><id_range><min>0</min><max>232</max></id_range></domains>";

std::string GovernanceXml() {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- rgmt security init: the run's bus (docs/security.md) -->\n"
    << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\">\n"
    << "  <domain_access_rules>\n"
    << "    <domain_rule>\n"
    << "      " << kDomains << "\n"
    << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
    << "      <enable_join_access_control>true</enable_join_access_control>\n"
    << "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
    << "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
    // NONE, not SIGN: with RTPS protection on, Fast DDS 2.9.1 aborts (an assertion,
    // SecurityManager::encode_rtps_message) when a message group's receivers are gone, seen
    // in the bus benchmark as participants come and go. Every submessage of every topic is
    // encrypted and signed anyway (metadata protection), and so are discovery and liveliness.
    << "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
    << "      <topic_access_rules>\n"
    << "        <topic_rule>\n"
    << "          <topic_expression>*</topic_expression>\n"
    << "          <enable_discovery_protection>true</enable_discovery_protection>\n"
    << "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
    << "          <enable_read_access_control>true</enable_read_access_control>\n"
    << "          <enable_write_access_control>true</enable_write_access_control>\n"
    << "          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
    << "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
    << "        </topic_rule>\n"
    << "      </topic_access_rules>\n"
    << "    </domain_rule>\n"
    << "  </domain_access_rules>\n"
    << "</dds>\n";
  return x.str();
}

struct Grant {
  std::string role, subject;
};

std::string PermissionsXml(const std::vector<Grant>& grants, const SecurityInitOptions& o) {
  const std::time_t now = std::time(nullptr);
  const std::string not_before = LocalTime(now + std::time_t{86400} * (o.start_days - 1));
  const std::string not_after = LocalTime(now + std::time_t{86400} * (o.start_days + o.valid_days));
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- rgmt security init: what each role of the run may publish and subscribe -->\n"
    << "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\">\n"
    << "  <permissions>\n";
  for (const Grant& g : grants) {
    const std::vector<std::string> publish = RolePublishTopics(g.role).value();
    x << "    <grant name=\"" << g.role << "\">\n"
      << "      <subject_name>" << g.subject << "</subject_name>\n"
      << "      <validity><not_before>" << not_before << "</not_before><not_after>" << not_after
      << "</not_after></validity>\n"
      << "      <allow_rule>\n"
      << "        " << kDomains << "\n"
      << "        <publish><topics>";
    // The deploy role streams mocap into any run; the run's roles are granted only theirs.
    const std::string run = g.role == "deploy" || o.bus_run_id.empty() ? "*" : o.bus_run_id;
    for (const std::string& t : publish) x << "<topic>rgmt/" << run << "/" << t << "</topic>";
    x << "</topics></publish>\n"
      << "        <subscribe><topics>";
    // The run's roles read the run's topics; deploy / stream only the mocap stream.
    if (g.role == "deploy") {
      x << "<topic>rgmt/*/" << RunTopic("mocap").name << "</topic>";
    } else {
      x << "<topic>rgmt/" << run << "/*</topic>";
    }
    x << "</topics></subscribe>\n"
      << "      </allow_rule>\n"
      << "      <default>DENY</default>\n"
      << "    </grant>\n";
  }
  x << "  </permissions>\n"
    << "</dds>\n";
  return x.str();
}

Status WriteTo(const fs::path& path, const std::string& bytes, bool secret) {
  RGMT_RETURN_IF_ERROR(WriteFileAtomic(path.string(), bytes));
  if (secret && ::chmod(path.c_str(), 0600) != 0)
    return InternalError(path.string() + ": chmod 600 failed");
  return OkStatus();
}

Status WriteDir(const fs::path& dir, const SecurityInitOptions& o) {
  RGMT_ASSIGN_OR_RETURN(Key ca_key, NewKey());
  // Subjects of this folder's own (OU=run <id>): a participant tells another run's CA by the
  // name in its identity token (dds.ca.sn) before any handshake, and two folders' role
  // certificates never share a subject (Fast DDS derives the participant GUID from it).
  unsigned char id[4];
  if (RAND_bytes(id, sizeof id) != 1) return SslError("CA id");
  char hex[9];
  std::snprintf(hex, sizeof hex, "%02x%02x%02x%02x", id[0], id[1], id[2], id[3]);
  const std::string unit = std::string("run ") + hex;
  RGMT_ASSIGN_OR_RETURN(Cert ca,
                        NewCertificate("rgmt run CA", unit, o, ca_key.get(), nullptr, nullptr));
  RGMT_ASSIGN_OR_RETURN(std::string ca_pem, CertPem(ca.get()));
  RGMT_ASSIGN_OR_RETURN(std::string ca_key_pem, KeyPem(ca_key.get()));
  RGMT_RETURN_IF_ERROR(WriteTo(dir / "ca.pem", ca_pem, false));
  RGMT_RETURN_IF_ERROR(WriteTo(dir / kCaKeyStaged, ca_key_pem, true));
  std::vector<Grant> grants;
  for (const std::string& role : SecurityRoles()) {
    RGMT_ASSIGN_OR_RETURN(Key key, NewKey());
    RGMT_ASSIGN_OR_RETURN(Cert cert,
                          NewCertificate(role, unit, o, key.get(), ca.get(), ca_key.get()));
    RGMT_ASSIGN_OR_RETURN(std::string cert_pem, CertPem(cert.get()));
    RGMT_ASSIGN_OR_RETURN(std::string key_pem, KeyPem(key.get()));
    std::error_code ec;
    fs::create_directory(dir / role, ec);
    if (ec) return InternalError((dir / role).string() + ": " + ec.message());
    RGMT_RETURN_IF_ERROR(WriteTo(dir / role / "cert.pem", cert_pem, false));
    RGMT_RETURN_IF_ERROR(WriteTo(dir / role / "key.pem", key_pem, true));
    grants.push_back({role, SubjectRfc2253(cert.get())});
  }
  const std::string governance = GovernanceXml();
  const std::string permissions = PermissionsXml(grants, o);
  RGMT_ASSIGN_OR_RETURN(std::string governance_p7s, SmimeSign(governance, ca.get(), ca_key.get()));
  RGMT_ASSIGN_OR_RETURN(std::string permissions_p7s,
                        SmimeSign(permissions, ca.get(), ca_key.get()));
  RGMT_RETURN_IF_ERROR(WriteTo(dir / "governance.xml", governance, false));
  RGMT_RETURN_IF_ERROR(WriteTo(dir / "governance.p7s", governance_p7s, false));
  RGMT_RETURN_IF_ERROR(WriteTo(dir / "permissions.xml", permissions, false));
  RGMT_RETURN_IF_ERROR(WriteTo(dir / "permissions.p7s", permissions_p7s, false));
  if (!o.bus_run_id.empty()) {
    RGMT_RETURN_IF_ERROR(WriteTo(dir / "run.txt", o.bus_run_id + "\n", false));
  }
  // Each role's folder holds the public material too: it is all a node of that role needs.
  for (const std::string& role : SecurityRoles()) {
    if (!o.bus_run_id.empty() && role != "deploy") {
      RGMT_RETURN_IF_ERROR(WriteTo(dir / role / "run.txt", o.bus_run_id + "\n", false));
    }
    RGMT_RETURN_IF_ERROR(WriteTo(dir / role / "ca.pem", ca_pem, false));
    RGMT_RETURN_IF_ERROR(WriteTo(dir / role / "governance.p7s", governance_p7s, false));
    RGMT_RETURN_IF_ERROR(WriteTo(dir / role / "permissions.p7s", permissions_p7s, false));
  }
  return OkStatus();
}

StatusOr<Cert> ReadCert(const std::string& path) {
  Bio bio(BIO_new_file(path.c_str(), "r"));
  Cert cert(bio ? PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!cert) {
    ERR_clear_error();
    return InvalidArgumentError(path + ": not a PEM certificate");
  }
  return cert;
}

StatusOr<Key> ReadKey(const std::string& path) {
  Bio bio(BIO_new_file(path.c_str(), "r"));
  Key key(bio ? PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!key) {
    ERR_clear_error();
    return InvalidArgumentError(path + ": not a PEM private key (without a password)");
  }
  return key;
}

Status VerifySmime(const std::string& path, X509_STORE* store) {
  Bio in(BIO_new_file(path.c_str(), "r"));
  BIO* raw_data = nullptr;
  Pkcs7 p7(in ? SMIME_read_PKCS7(in.get(), &raw_data) : nullptr);
  Bio data(raw_data);
  Bio out(BIO_new(BIO_s_mem()));
  if (!p7 || PKCS7_verify(p7.get(), nullptr, store, data.get(), out.get(), PKCS7_TEXT) != 1) {
    ERR_clear_error();
    return InvalidArgumentError(path + ": not an S/MIME document signed by this folder's ca.pem");
  }
  return OkStatus();
}

}  // namespace

const std::vector<std::string>& SecurityRoles() {
  static const std::vector<std::string> roles = {"coordinator", "learner", "actor", "deploy"};
  return roles;
}

StatusOr<std::vector<std::string>> RolePublishTopics(const std::string& role) {
  const std::vector<std::string>& roles = SecurityRoles();
  const auto it = std::find(roles.begin(), roles.end(), role);
  if (it == roles.end()) {
    return InvalidArgumentError("security role '" + role +
                                "' is not one of coordinator, learner, actor, deploy");
  }
  const uint8_t bit = static_cast<uint8_t>(1u << (it - roles.begin()));
  std::vector<std::string> topics;
  for (const TopicSpec& t : kRunTopics) {
    if (t.publishers & bit) topics.emplace_back(t.name);
  }
  return topics;
}

Status InitSecurityDir(const std::string& dir_text, const SecurityInitOptions& o) {
  if (o.valid_days < 1)
    return InvalidArgumentError("valid days (" + std::to_string(o.valid_days) + ") must be >= 1");
  if (dir_text.empty()) return InvalidArgumentError("security folder: empty path");
  std::error_code ec;
  const fs::path dir = fs::absolute(fs::path(dir_text)).lexically_normal();
  const fs::path target = dir.has_filename() ? dir : dir.parent_path();
  const bool exists = fs::exists(target, ec);
  if (exists && !fs::is_directory(target, ec))
    return FailedPreconditionError(target.string() + ": exists and is not a folder");
  if (exists && !fs::is_empty(target, ec) && !o.force) {
    return FailedPreconditionError(target.string() +
                                   ": exists and is not empty (--force replaces it)");
  }
  if (!fs::exists(target.parent_path(), ec))
    RGMT_RETURN_IF_ERROR(MakeDirs(target.parent_path().string()));
  // Built beside the target, renamed into place.
  const fs::path tmp = target.parent_path() /
                       ("." + target.filename().string() + ".tmp" + std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  if (!fs::create_directory(tmp, ec) || ec)
    return InternalError(tmp.string() + ": " + ec.message());
  ::chmod(tmp.c_str(), 0700);
  Status s = WriteDir(tmp, o);
  if (s.ok() && exists) {
    fs::remove_all(target, ec);
    if (ec) s = InternalError(target.string() + ": could not replace it: " + ec.message());
  }
  const fs::path ca_key = CaKeyPath(target.string());
  if (s.ok()) {
    fs::rename(tmp / kCaKeyStaged, ca_key, ec);
    if (ec) s = InternalError(ca_key.string() + ": rename: " + ec.message());
  }
  if (s.ok()) {
    fs::rename(tmp, target, ec);
    if (ec) s = InternalError(target.string() + ": rename: " + ec.message());
  }
  if (!s.ok()) fs::remove_all(tmp, ec);
  return s;
}

StatusOr<std::string> SecurityRunOf(const std::string& dir) {
  std::error_code ec;
  const fs::path file = fs::path(dir) / "run.txt";
  if (!fs::exists(file, ec)) return std::string();
  RGMT_ASSIGN_OR_RETURN(std::string text, ReadFile(file.string()));
  if (!text.empty() && text.back() == '\n') text.pop_back();
  if (text.empty() || text.find_first_of("\n/* ") != std::string::npos) {
    return Status(StatusCode::kDataLoss, file.string() + ": not one run id (\"<run_id>.<nonce>\")");
  }
  return text;
}

std::string CaKeyPath(const std::string& dir) {
  const fs::path d = fs::absolute(fs::path(dir)).lexically_normal();
  const fs::path target = d.has_filename() ? d : d.parent_path();
  return (target.parent_path() / (target.filename().string() + ".ca.key")).string();
}

StatusOr<SecurityFiles> FindSecurityFiles(const std::string& dir_text, const std::string& role) {
  RGMT_RETURN_IF_ERROR(RolePublishTopics(role).status());
  std::error_code ec;
  const fs::path dir = fs::absolute(fs::path(dir_text), ec).lexically_normal();
  // DIR of `rgmt security init`, or one role's folder of it handed out alone.
  const fs::path own = fs::is_regular_file(dir / "cert.pem", ec) ? dir : dir / role;
  SecurityFiles f;
  f.identity_ca = (own / "ca.pem").string();
  f.certificate = (own / "cert.pem").string();
  f.private_key = (own / "key.pem").string();
  f.governance = (own / "governance.p7s").string();
  f.permissions = (own / "permissions.p7s").string();
  for (const std::string* p :
       {&f.identity_ca, &f.certificate, &f.private_key, &f.governance, &f.permissions}) {
    if (!fs::is_regular_file(*p, ec)) {
      return NotFoundError("security folder '" + dir_text + "': " + *p +
                           " is missing (run `rgmt security init " + dir_text + "`)");
    }
  }
  return f;
}

Status VerifySecurityRole(const std::string& dir, const std::string& role) {
  RGMT_ASSIGN_OR_RETURN(SecurityFiles f, FindSecurityFiles(dir, role));
  RGMT_ASSIGN_OR_RETURN(Cert ca, ReadCert(f.identity_ca));
  Store store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca.get()) != 1)
    return SslError("certificate store");
  RGMT_ASSIGN_OR_RETURN(Cert cert, ReadCert(f.certificate));
  RGMT_ASSIGN_OR_RETURN(Key key, ReadKey(f.private_key));
  StoreCtx ctx(X509_STORE_CTX_new());
  if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr) != 1)
    return SslError("verify context");
  if (X509_verify_cert(ctx.get()) != 1) {
    const int err = X509_STORE_CTX_get_error(ctx.get());
    ERR_clear_error();
    // Out of its validity (a run folder kept past --valid-days): say which file and when.
    if (err == X509_V_ERR_CERT_HAS_EXPIRED || err == X509_V_ERR_CERT_NOT_YET_VALID) {
      X509* bad = X509_STORE_CTX_get_current_cert(ctx.get());
      const bool is_ca = bad != nullptr && X509_cmp(bad, ca.get()) == 0;
      const bool expired = err == X509_V_ERR_CERT_HAS_EXPIRED;
      const ASN1_TIME* when = bad == nullptr ? nullptr
                              : expired      ? X509_get0_notAfter(bad)
                                             : X509_get0_notBefore(bad);
      Bio out(BIO_new(BIO_s_mem()));
      if (out && when != nullptr) ASN1_TIME_print(out.get(), when);
      return InvalidArgumentError((is_ca ? f.identity_ca : f.certificate) +
                                  (expired ? ": expired on " : ": not valid before ") +
                                  (out ? BioText(out.get()) : std::string("?")) +
                                  "; make a new folder with `rgmt security init DIR --force`");
    }
    return InvalidArgumentError(f.certificate + ": does not verify against " + f.identity_ca +
                                " (" + X509_verify_cert_error_string(err) + ")");
  }
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    ERR_clear_error();
    return InvalidArgumentError(f.private_key + ": is not the key of " + f.certificate);
  }
  char cn[64] = {};
  X509_NAME_get_text_by_NID(X509_get_subject_name(cert.get()), NID_commonName, cn, sizeof cn);
  if (role != cn) {
    return InvalidArgumentError(f.certificate + ": is the '" + cn + "' role's certificate, not '" +
                                role + "''s");
  }
  RGMT_RETURN_IF_ERROR(VerifySmime(f.governance, store.get()));
  return VerifySmime(f.permissions, store.get());
}

StatusOr<std::string> IdentityCaSubject(const std::string& dir) {
  RGMT_ASSIGN_OR_RETURN(SecurityFiles f, FindSecurityFiles(dir, SecurityRoles().front()));
  RGMT_ASSIGN_OR_RETURN(Cert ca, ReadCert(f.identity_ca));
  char* text = X509_NAME_oneline(X509_get_subject_name(ca.get()), nullptr, 0);
  if (text == nullptr) return SslError(f.identity_ca + ": subject");
  std::string subject = text;
  OPENSSL_free(text);
  return subject;
}

Status VerifySecurityDir(const std::string& dir) {
  std::error_code ec;
  const fs::path d = fs::absolute(fs::path(dir), ec).lexically_normal();
  if (fs::is_regular_file(d / "cert.pem", ec)) {  // one role's folder
    RGMT_ASSIGN_OR_RETURN(Cert cert, ReadCert((d / "cert.pem").string()));
    char cn[64] = {};
    X509_NAME_get_text_by_NID(X509_get_subject_name(cert.get()), NID_commonName, cn, sizeof cn);
    if (!RolePublishTopics(cn).ok()) {
      return InvalidArgumentError((d / "cert.pem").string() + ": names no role ('" + cn + "')");
    }
    return VerifySecurityRole(dir, cn);
  }
  for (const std::string& role : SecurityRoles())
    RGMT_RETURN_IF_ERROR(VerifySecurityRole(dir, role));
  // DIR's own copies of the documents, against DIR/ca.pem.
  RGMT_ASSIGN_OR_RETURN(Cert ca, ReadCert((d / "ca.pem").string()));
  Store store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca.get()) != 1)
    return SslError("certificate store");
  RGMT_RETURN_IF_ERROR(VerifySmime((d / "governance.p7s").string(), store.get()));
  return VerifySmime((d / "permissions.p7s").string(), store.get());
}

}  // namespace rgmt::bus
