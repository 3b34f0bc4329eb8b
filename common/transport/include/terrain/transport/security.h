#pragma once
// DDS Security for a participant (Fast DDS built-in plugins DDS:Auth:PKI-DH,
// DDS:Access:Permissions, DDS:Crypto:AES-GCM-GMAC), configured from one host's security
// directory as made by deploy/security/make-security.sh OUTDIR (OUTDIR/robot, OUTDIR/workstation).
#include <string>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include "terrain/transport/errors.h"

namespace terrain {
namespace transport {

// Absolute paths of the six files of a security directory.
struct SecurityFiles {
  std::string identity_ca;     // identity_ca.pem: CA that signed every participant's certificate
  std::string certificate;     // cert.pem: this host's certificate
  std::string private_key;     // key.pem: this host's private key (unencrypted PEM)
  std::string permissions_ca;  // permissions_ca.pem: CA that signed governance and permissions
  std::string governance;      // governance.p7s: S/MIME-signed domain governance
  std::string permissions;     // permissions.p7s: S/MIME-signed permissions of this host
};

// Checks that `dir` holds the six files, each a readable, non-empty file of the expected kind
// (PEM certificate, PEM private key, S/MIME document). Throws TransportError naming the first
// file that is missing, unreadable or of the wrong kind (or the directory itself).
SecurityFiles CheckSecurityDir(const std::string& dir);

// Sets the dds.sec.* participant properties that enable authentication, access control and
// encryption with `files`.
void AddSecurityProperties(const SecurityFiles& files,
                           eprosima::fastdds::dds::DomainParticipantQos* qos);

}  // namespace transport
}  // namespace terrain
