// adpro-eval's configuration names (the header of eval_main.cc): "adp10", "ddpm100",
// "adp10-nosgc:step_size=30", "registration", ... Each is the base policy (the server's,
// from deploy/server.yaml) with the changes its name says, so "adp10" is the served policy.
#pragma once
#include <string>

#include "adpro/pipeline/policy.h"
#include "adpro/status.h"

namespace adpro::eval {

struct Configuration {
  std::string name;
  PolicyOptions options;
  bool registration_only = false;  // "registration": the registered pose is the action
};

// kInvalidArgument naming the configuration for an unknown kind, suffix or knob.
StatusOr<Configuration> ParseConfiguration(const std::string& full_name, const PolicyOptions& base);

}  // namespace adpro::eval
