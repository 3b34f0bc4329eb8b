#include "terrain/transport/security.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

namespace terrain {
namespace transport {
namespace {

namespace fs = std::filesystem;

// Reads the whole file or throws naming it (and what it is for).
std::string ReadSecurityFile(const fs::path& path, const std::string& role) {
  const std::string name = "DDS security file '" + path.string() + "' (" + role + ")";
  std::error_code ec;
  if (!fs::exists(path, ec)) throw TransportError(name + " does not exist");
  if (!fs::is_regular_file(path, ec)) throw TransportError(name + " is not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TransportError(name + " cannot be read (permissions?)");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw TransportError(name + " cannot be read");
  if (text.empty()) throw TransportError(name + " is empty");
  return text;
}

std::string CheckFile(const fs::path& dir, const std::string& file, const std::string& role,
                      const std::string& marker, const std::string& kind) {
  const fs::path path = dir / file;
  const std::string text = ReadSecurityFile(path, role);
  if (text.find(marker) == std::string::npos) {
    throw TransportError("DDS security file '" + path.string() + "' (" + role + ") is not " + kind);
  }
  return path.string();
}

void Set(eprosima::fastdds::dds::DomainParticipantQos* qos, const std::string& name,
         const std::string& value) {
  qos->properties().properties().emplace_back(name, value);
}

}  // namespace

SecurityFiles CheckSecurityDir(const std::string& dir) {
  std::error_code ec;
  const fs::path root = fs::absolute(dir, ec);
  if (ec || !fs::is_directory(root, ec)) {
    throw TransportError("DDS security directory '" + dir +
                         "' does not exist (make it with deploy/security/make-security.sh)");
  }
  const std::string pem_cert = "-----BEGIN CERTIFICATE-----";
  const std::string smime = "application/x-pkcs7-signature";
  SecurityFiles files;
  files.identity_ca = CheckFile(root, "identity_ca.pem", "identity CA", pem_cert, "a PEM certificate");
  files.certificate = CheckFile(root, "cert.pem", "identity certificate", pem_cert, "a PEM certificate");
  files.private_key = CheckFile(root, "key.pem", "private key", "PRIVATE KEY-----", "a PEM private key");
  if (ReadSecurityFile(files.private_key, "private key").find("ENCRYPTED") != std::string::npos) {
    throw TransportError("DDS security file '" + files.private_key +
                         "' (private key) is password-protected; the services need it unencrypted");
  }
  files.permissions_ca =
      CheckFile(root, "permissions_ca.pem", "permissions CA", pem_cert, "a PEM certificate");
  files.governance = CheckFile(root, "governance.p7s", "signed governance", smime,
                               "an S/MIME-signed document (openssl smime -sign)");
  files.permissions = CheckFile(root, "permissions.p7s", "signed permissions", smime,
                                "an S/MIME-signed document (openssl smime -sign)");
  return files;
}

void AddSecurityProperties(const SecurityFiles& files,
                           eprosima::fastdds::dds::DomainParticipantQos* qos) {
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  Set(qos, "dds.sec.auth.plugin", "builtin.PKI-DH");
  Set(qos, auth + "identity_ca", "file://" + files.identity_ca);
  Set(qos, auth + "identity_certificate", "file://" + files.certificate);
  Set(qos, auth + "private_key", "file://" + files.private_key);
  Set(qos, "dds.sec.access.plugin", "builtin.Access-Permissions");
  Set(qos, access + "permissions_ca", "file://" + files.permissions_ca);
  Set(qos, access + "governance", "file://" + files.governance);
  Set(qos, access + "permissions", "file://" + files.permissions);
  Set(qos, "dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace transport
}  // namespace terrain
