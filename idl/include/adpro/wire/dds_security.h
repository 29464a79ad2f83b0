// DDS Security for one participant: the files of its identity and permissions, checked
// before Fast DDS sees them (so that a broken file is named, never a silent plain
// participant), and turned into the participant properties of Fast DDS's built-in plugins
// (PKI-DH authentication, permissions access control, AES-GCM-GMAC crypto). docs/security.md.
#pragma once
#include <string>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace adpro::wire {

struct SecurityFiles {
  std::string identity_ca;           // PEM: the CA that signs every participant's certificate
  std::string identity_certificate;  // PEM: this participant's certificate
  std::string private_key;           // PEM: its key
  std::string permissions_ca;        // PEM: the CA that signs governance and permissions
  std::string governance;            // S/MIME signed governance document
  std::string permissions;           // S/MIME signed permissions of this participant
  std::string identity_crl;          // PEM revocation list of the identity CA; optional

  // True when any file is set: security is then on, and every required file must be there.
  bool enabled() const;
};

// The files of a folder made by deploy/security/adpro-pki enroll: identity_ca.pem, cert.pem,
// key.pem, permissions_ca.pem, governance.p7s, permissions.p7s and identity_crl.pem (the
// last only if present).
SecurityFiles SecurityFilesInFolder(const std::string& folder);

// Empty when the files are complete and verify, else what is wrong, naming the file:
// a required file not set or unreadable; a certificate that does not parse, is not signed by
// the identity CA, has expired or is revoked by the revocation list; a key that is not the
// certificate's; a governance or permissions document whose signature does not verify against
// the permissions CA; permissions without a grant for the certificate's subject.
std::string CheckSecurityFiles(const SecurityFiles& files);

// The subject of the certificate in RFC 2253 form ("CN=robot1,OU=robot,O=adpro lab"), as
// access control matches it against the grants; empty if it does not parse.
std::string CertificateSubject(const std::string& certificate_path);

// Sets the properties of the three built-in plugins with these files on `qos` (absolute
// file:// URIs), replacing any dds.sec.* property the profile had.
void AddSecurityProperties(const SecurityFiles& files, eprosima::fastdds::dds::DomainParticipantQos* qos);

// Why Fast DDS may have refused to create a writer (`action` "publish") or reader
// ("subscribe") of `topic`: under security, access control refuses what the permissions do
// not grant, so the text names the grant and the file; empty without security.
std::string PermissionHint(const SecurityFiles& files, const std::string& action, const std::string& topic);

// The first dds.sec.* property of `qos` (from an XML profile), or empty.
std::string FirstSecurityProperty(const eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace adpro::wire
