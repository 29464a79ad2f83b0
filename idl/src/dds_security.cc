#include "adpro/wire/dds_security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <filesystem>
#include <memory>
#include <vector>

namespace adpro::wire {
namespace {

namespace fs = std::filesystem;

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Cert = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Crl = std::unique_ptr<X509_CRL, Deleter<X509_CRL, X509_CRL_free>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

// OpenSSL's reason for the last failure, and the error queue emptied.
std::string OpensslReason() {
  std::string reason;
  while (unsigned long e = ERR_get_error()) {
    char buffer[256];
    ERR_error_string_n(e, buffer, sizeof(buffer));
    reason = buffer;  // the last is the outermost
  }
  return reason.empty() ? "no reason given" : reason;
}

Bio OpenFile(const std::string& path) { return Bio(BIO_new_file(path.c_str(), "r")); }

Cert ReadCertificate(const std::string& path) {
  Bio in = OpenFile(path);
  return in ? Cert(PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr)) : nullptr;
}

Store StoreOf(X509* ca) {
  Store store(X509_STORE_new());
  if (store && ca != nullptr) X509_STORE_add_cert(store.get(), ca);
  return store;
}

// The signed text of an S/MIME document, or empty with *error set (naming `what`).
std::string VerifySigned(const std::string& path, const std::string& what, X509* ca, const std::string& ca_path,
                         std::string* error) {
  Bio in = OpenFile(path);
  BIO* content = nullptr;
  Pkcs7 p7(in ? SMIME_read_PKCS7(in.get(), &content) : nullptr);
  Bio content_owner(content);
  if (!p7) {
    *error = what + " " + path + ": not an S/MIME signed document (" + OpensslReason() + ")";
    return "";
  }
  Store store = StoreOf(ca);
  Bio out(BIO_new(BIO_s_mem()));
  // As Fast DDS verifies it (Permissions.cpp): against the permissions CA, text mode.
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    *error = what + " " + path + ": its signature does not verify against the permissions CA " + ca_path + " (" +
             OpensslReason() + ")";
    return "";
  }
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

// Set and a regular file; whether it can be read, OpenSSL says when it opens it.
std::string Present(const std::string& path, const std::string& key) {
  if (path.empty()) return key + ": not set";
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return key + ": " + path + " is not a file";
  return "";
}

std::string SubjectOf(X509* cert) {
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

std::string FileUri(const std::string& path) {
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec);
  return "file://" + (ec ? path : absolute.lexically_normal().string());
}

}  // namespace

bool SecurityFiles::enabled() const {
  return !identity_ca.empty() || !identity_certificate.empty() || !private_key.empty() || !permissions_ca.empty() ||
         !governance.empty() || !permissions.empty() || !identity_crl.empty();
}

SecurityFiles SecurityFilesInFolder(const std::string& folder) {
  const fs::path dir(folder);
  SecurityFiles files;
  files.identity_ca = (dir / "identity_ca.pem").string();
  files.identity_certificate = (dir / "cert.pem").string();
  files.private_key = (dir / "key.pem").string();
  files.permissions_ca = (dir / "permissions_ca.pem").string();
  files.governance = (dir / "governance.p7s").string();
  files.permissions = (dir / "permissions.p7s").string();
  std::error_code ec;
  if (fs::exists(dir / "identity_crl.pem", ec)) files.identity_crl = (dir / "identity_crl.pem").string();
  return files;
}

std::string CertificateSubject(const std::string& certificate_path) {
  Cert cert = ReadCertificate(certificate_path);
  return cert ? SubjectOf(cert.get()) : "";
}

std::string CheckSecurityFiles(const SecurityFiles& f) {
  ERR_clear_error();
  const std::vector<std::pair<const std::string*, const char*>> required = {
      {&f.identity_ca, "identity_ca"},       {&f.identity_certificate, "identity_certificate"},
      {&f.private_key, "private_key"},       {&f.permissions_ca, "permissions_ca"},
      {&f.governance, "governance"},         {&f.permissions, "permissions"}};
  for (const auto& [path, key] : required) {
    if (std::string bad = Present(*path, key); !bad.empty()) return "security: " + bad;
  }
  if (!f.identity_crl.empty()) {
    if (std::string bad = Present(f.identity_crl, "identity_crl"); !bad.empty()) return "security: " + bad;
  }
  Cert identity_ca = ReadCertificate(f.identity_ca);
  if (!identity_ca) return "security: identity_ca " + f.identity_ca + ": not a PEM certificate (" + OpensslReason() + ")";
  Cert permissions_ca = ReadCertificate(f.permissions_ca);
  if (!permissions_ca) {
    return "security: permissions_ca " + f.permissions_ca + ": not a PEM certificate (" + OpensslReason() + ")";
  }
  Cert cert = ReadCertificate(f.identity_certificate);
  if (!cert) {
    return "security: identity_certificate " + f.identity_certificate + ": not a PEM certificate (" + OpensslReason() +
           ")";
  }
  Store store = StoreOf(identity_ca.get());
  if (!f.identity_crl.empty()) {
    Bio in = OpenFile(f.identity_crl);
    Crl crl(in ? PEM_read_bio_X509_CRL(in.get(), nullptr, nullptr, nullptr) : nullptr);
    if (!crl) return "security: identity_crl " + f.identity_crl + ": not a PEM revocation list (" + OpensslReason() + ")";
    X509_STORE_add_crl(store.get(), crl.get());
    X509_STORE_set_flags(store.get(), X509_V_FLAG_CRL_CHECK);
  }
  StoreCtx ctx(X509_STORE_CTX_new());
  if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr) != 1) {
    return "security: cannot set up the certificate check (" + OpensslReason() + ")";
  }
  if (X509_verify_cert(ctx.get()) != 1) {
    return "security: identity_certificate " + f.identity_certificate + " does not verify against the identity CA " +
           f.identity_ca + (f.identity_crl.empty() ? "" : " and the revocation list " + f.identity_crl) + ": " +
           X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get()));
  }
  {
    Bio in = OpenFile(f.private_key);
    Key key(in ? PEM_read_bio_PrivateKey(in.get(), nullptr, nullptr, nullptr) : nullptr);
    if (!key) return "security: private_key " + f.private_key + ": not a PEM private key (" + OpensslReason() + ")";
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      return "security: private_key " + f.private_key + " is not the key of identity_certificate " +
             f.identity_certificate;
    }
  }
  std::string error;
  if (VerifySigned(f.governance, "security: governance", permissions_ca.get(), f.permissions_ca, &error).empty() &&
      !error.empty()) {
    return error;
  }
  const std::string permissions =
      VerifySigned(f.permissions, "security: permissions", permissions_ca.get(), f.permissions_ca, &error);
  if (!error.empty()) return error;
  const std::string subject = SubjectOf(cert.get());
  if (permissions.find("<subject_name>" + subject + "</subject_name>") == std::string::npos) {
    return "security: permissions " + f.permissions + " has no grant for '" + subject + "', the subject of " +
           f.identity_certificate;
  }
  return "";
}

void AddSecurityProperties(const SecurityFiles& f, eprosima::fastdds::dds::DomainParticipantQos* qos) {
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  std::vector<std::pair<std::string, std::string>> values = {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {auth + "identity_ca", FileUri(f.identity_ca)},
      {auth + "identity_certificate", FileUri(f.identity_certificate)},
      {auth + "private_key", FileUri(f.private_key)},
      // FASTDDS.md: the access plugin's key is dds.sec.access.plugin (the 2.9 docs print another).
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", FileUri(f.permissions_ca)},
      {access + "governance", FileUri(f.governance)},
      {access + "permissions", FileUri(f.permissions)},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"}};
  if (!f.identity_crl.empty()) values.emplace_back(auth + "identity_crl", FileUri(f.identity_crl));
  // The profile's own value of any of these goes (its files are never half used); its other
  // dds.sec.* settings stay.
  auto& properties = qos->properties().properties();
  std::vector<eprosima::fastrtps::rtps::Property> kept;
  for (const auto& p : properties) {
    bool replaced = p.name() == auth + "identity_crl";
    for (const auto& [name, value] : values) replaced = replaced || p.name() == name;
    if (!replaced) kept.push_back(p);
  }
  for (const auto& [name, value] : values) kept.emplace_back(name, value);
  properties = std::move(kept);
}

std::string PermissionHint(const SecurityFiles& files, const std::string& action, const std::string& topic) {
  if (!files.enabled()) return "";
  return "DDS Security: the permissions " + files.permissions + " of " + CertificateSubject(files.identity_certificate) +
         " do not grant " + action + " on '" + topic + "'";
}

std::string FirstSecurityProperty(const eprosima::fastdds::dds::DomainParticipantQos& qos) {
  for (const auto& p : qos.properties().properties()) {
    if (p.name().rfind("dds.sec.", 0) == 0) return p.name();
  }
  return "";
}

}  // namespace adpro::wire
