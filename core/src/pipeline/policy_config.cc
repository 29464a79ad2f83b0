#include "adpro/pipeline/policy_config.h"

#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "adpro/config/yaml_section.h"

namespace adpro {
namespace {

Status ReadPolicySectionUnchecked(const YAML::Node& section, PolicyOptions* p) {
  config::YamlSection policy(section, "policy.");
  for (Status s : {policy.Get("steps", &p->sampler.steps),
                   policy.Get("inc_start_step", &p->inc_start_step),
                   policy.Get("inc_min_fitness", &p->inc_min_fitness),
                   policy.Get("guidance_rate", &p->guidance.guidance_rate),
                   policy.Get("guidance_points", &p->guidance_points),
                   policy.Get("registration_points", &p->registration.num_points),
                   policy.Get("registration_voxel_m", &p->registration.voxel_size_m),
                   policy.Get("registration_normal_radius_m", &p->registration.features.normal_radius_m),
                   policy.Get("registration_feature_radius_m", &p->registration.features.feature_radius_m),
                   policy.Get("registration_max_attempts", &p->registration.max_attempts),
                   policy.Get("registration_retry_below_fitness", &p->registration.retry_below_fitness),
                   policy.Get("registration_refine_points", &p->registration.refinement.max_points),
                   policy.Get("registration_refine_iterations", &p->registration.refinement.outer_iterations),
                   policy.Get("registration_screen_points", &p->registration.screen_points),
                   policy.Get("registration_screen_iterations", &p->registration.screen_outer_iterations),
                   policy.Get("registration_retry_when_fgr_fails", &p->registration.retry_when_fgr_fails),
                   policy.Get("gripper_self_filter", &p->inc_self_filter.enabled),
                   policy.Get("palm_underside_z_m", &p->inc_self_filter.palm_underside_z_m),
                   policy.Get("gripper_margin_m", &p->inc_self_filter.margin_m),
                   policy.CheckUnknown()}) {
    if (!s.ok()) return s;
  }
  return Status::Ok();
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
