// The tuned knobs of a policy by the names the server's YAML gives them (policy.<key>):
// one list for reading deploy/server.yaml and for comparing two policies, so a test can
// check key by key that the served policy, core's defaults and adpro-eval's adp10 are the
// same policy, and a key added to the YAML cannot be left out of that check.
#pragma once
#include <string>
#include <vector>

#include "adpro/pipeline/policy.h"

namespace adpro {

// Calls visit(key, field of each policy...) for every key of the `policy:` section.
template <typename Visit, typename... Policy>
void VisitPolicyKeys(Visit&& visit, Policy&... p) {
  visit("steps", p.sampler.steps...);
  visit("inc_start_step", p.inc_start_step...);
  visit("inc_min_fitness", p.inc_min_fitness...);
  visit("guidance_rate", p.guidance.guidance_rate...);
  visit("guidance_points", p.guidance_points...);
  visit("registration_points", p.registration.num_points...);
  visit("registration_voxel_m", p.registration.voxel_size_m...);
  visit("registration_normal_radius_m", p.registration.features.normal_radius_m...);
  visit("registration_feature_radius_m", p.registration.features.feature_radius_m...);
  visit("registration_max_attempts", p.registration.max_attempts...);
  visit("registration_retry_below_fitness", p.registration.retry_below_fitness...);
  visit("registration_refine_points", p.registration.refinement.max_points...);
  visit("registration_refine_iterations", p.registration.refinement.outer_iterations...);
  visit("registration_screen_points", p.registration.screen_points...);
  visit("registration_screen_iterations", p.registration.screen_outer_iterations...);
  visit("registration_retry_when_fgr_fails", p.registration.retry_when_fgr_fails...);
  visit("gripper_self_filter", p.inc_self_filter.enabled...);
  visit("palm_underside_z_m", p.inc_self_filter.palm_underside_z_m...);
  visit("gripper_margin_m", p.inc_self_filter.margin_m...);
  visit("twin_choice", p.twin_choice.enabled...);
  visit("twin_choice_probe_steps", p.twin_choice.probe_steps...);
  visit("twin_choice_disagreement_m", p.twin_choice.disagreement_m...);
  visit("twin_choice_crop_radius_m", p.twin_choice.crop_radius_m...);
  visit("twin_choice_exclusion_m", p.twin_choice.exclusion_m...);
  visit("twin_choice_min_relative_fitness", p.twin_choice.min_relative_fitness...);
  visit("twin_choice_turns", p.twin_choice.turns...);
  visit("twin_choice_turn_disagreement_deg", p.twin_choice.turn_disagreement_deg...);
  visit("twin_choice_turn_min_relative_fitness", p.twin_choice.turn_min_relative_fitness...);
  visit("probe_start", p.inc_probe_start.enabled...);
  visit("probe_start_crop_margin_m", p.inc_probe_start.crop_margin_m...);
  visit("probe_start_min_fitness", p.inc_probe_start.min_fitness...);
  visit("probe_start_confirm_below_fitness", p.inc_probe_start.confirm_below_fitness...);
  visit("probe_start_points", p.inc_probe_start.points...);
  visit("probe_start_draws", p.inc_probe_start.draws...);
  visit("probe_start_search_radius_m", p.inc_probe_start.search_radius_m...);
  visit("probe_start_search_min_fitness", p.inc_probe_start.search_min_fitness...);
  visit("probe_start_search_crop_refine_min_fitness", p.inc_probe_start.search_crop_refine_min_fitness...);
  visit("probe_start_turns", p.inc_probe_start.turns...);
  visit("probe_start_turn_min_fitness", p.inc_probe_start.turn_min_fitness...);
  visit("probe_start_turn_screen_points", p.inc_probe_start.turn_screen_points...);
  visit("probe_start_turn_screen_iterations", p.inc_probe_start.turn_screen_iterations...);
}

// The keys (those above, then the method's switches that no YAML key sets: sampler,
// use_inc, use_og, use_sgc, guidance_step, step_size, chamfer) whose values differ between
// a and b; empty when both are the same policy.
std::vector<std::string> DifferingPolicyKeys(const PolicyOptions& a, const PolicyOptions& b);

}  // namespace adpro
