// The `policy:` section of adpro-server's YAML config (deploy/server.yaml): what a request
// leaves to the server. adpro-server serves it and adpro-eval evaluates it, so the policy a
// robot gets and the one B3 reports are read by the same code from the same file.
#pragma once
#include <string>

#include "adpro/pipeline/policy.h"
#include "adpro/status.h"

namespace YAML {
class Node;
}

namespace adpro {

// Reads the keys present in `section` over `*policy` (absent keys keep their value);
// unknown keys and unreadable values are kInvalidArgument naming "policy.<key>". Does not
// validate the result (PolicyOptions::Validate needs the model's timesteps).
Status ReadPolicySection(const YAML::Node& section, PolicyOptions* policy);

// The `policy:` section of the server config file at `path`, over PolicyOptions' defaults;
// the file's other sections are not read. kNotFound when the file cannot be opened.
StatusOr<PolicyOptions> ReadPolicyFromServerConfig(const std::string& path);

}  // namespace adpro
