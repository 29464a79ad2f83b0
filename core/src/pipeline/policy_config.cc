#include "adpro/pipeline/policy_config.h"

#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "adpro/config/yaml_section.h"
#include "adpro/pipeline/policy_keys.h"

namespace adpro {
namespace {

Status ReadPolicySectionUnchecked(const YAML::Node& section, PolicyOptions* p) {
  config::YamlSection policy(section, "policy.");
  Status status = Status::Ok();
  VisitPolicyKeys(
      [&](const char* key, auto& field) {
        if (status.ok()) status = policy.Get(key, &field);
      },
      *p);
  return status.ok() ? policy.CheckUnknown() : status;
}

}  // namespace

Status ReadPolicySection(const YAML::Node& section, PolicyOptions* policy) {
  // yaml-cpp throws on more than reading values (indexing a scalar as a mapping).
  try {
    return ReadPolicySectionUnchecked(section, policy);
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("policy: ") + e.what());
  }
}

StatusOr<PolicyOptions> ReadPolicyFromServerConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound("policy config: cannot open " + path);
  std::stringstream text;
  text << in.rdbuf();
  PolicyOptions policy;
  try {
    const YAML::Node root = YAML::Load(text.str());
    if (Status s = ReadPolicySection(root["policy"], &policy); !s.ok()) return Status(s.code(), path + ": " + s.message());
  } catch (const std::exception& e) {
    return InvalidArgument(path + ": not valid YAML: " + e.what());
  }
  return policy;
}

}  // namespace adpro
