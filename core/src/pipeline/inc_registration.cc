#include "adpro/pipeline/inc_registration.h"

#include <cmath>
#include <string>

#include "adpro/pipeline/policy.h"

namespace adpro {

RegistrationOptions TabletopIncRegistration() {
  RegistrationOptions r;
  r.num_points = 3072;
  r.features.normal_radius_m = 0.012;
  r.features.feature_radius_m = 0.03;
  r.retry_below_fitness = 0.7;
  r.max_attempts = 3;
  r.refinement.max_points = 512;
  r.refinement.outer_iterations = 8;
  r.screen_points = 512;
  r.screen_outer_iterations = 5;
  r.retry_when_fgr_fails = true;
  return r;
}

Status GripperSelfFilter::Validate() const {
  if (!(margin_m >= 0.0) || !std::isfinite(margin_m)) {
    return InvalidArgument("inc_self_filter.margin_m must be finite and >= 0");
  }
  if (!std::isfinite(palm_underside_z_m)) return InvalidArgument("inc_self_filter.palm_underside_z_m must be finite");
  return Status::Ok();
}

PointCloud HeldObjectPoints(const PointCloud& gripper, const Pose& world_T_gripper, double opening_m,
                            const GripperSelfFilter& filter) {
  if (!filter.enabled) return gripper;
  const Pose gripper_T_world = world_T_gripper.Inverse();
  const double half_inside = 0.5 * opening_m - filter.margin_m;
  PointCloud out;
  out.points.reserve(gripper.size());
  for (const auto& p : gripper.points) {
    const Eigen::Vector3d g = gripper_T_world.Apply(p.cast<double>());
    if (std::abs(g.y()) < half_inside && g.z() < filter.palm_underside_z_m - filter.margin_m) out.points.push_back(p);
  }
  return out;
}

Pose RegisteredGripperPose(const RegistrationResult& registration, const Pose& world_T_gripper_current) {
  return Pose::FromMatrix(registration.target_T_source) * world_T_gripper_current;
}

StatusOr<RegistrationResult> RegisterForInc(const PolicyInput& input, const PolicyOptions& options,
                                            FeatureCache* cache) {
  RegistrationOptions registration = options.registration;
  registration.seed = options.seed;
  if (!options.inc_self_filter.enabled) return RegisterClouds(input.gripper, input.scene, registration, cache);
  const PointCloud held =
      HeldObjectPoints(input.gripper, input.world_T_gripper_current, input.gripper_width_m, options.inc_self_filter);
  if (held.size() < registration.limits.min_points) {
    return FailedPrecondition("inc_self_filter: " + std::to_string(held.size()) + " of " +
                              std::to_string(input.gripper.size()) +
                              " gripper points are not the gripper's own (need " +
                              std::to_string(registration.limits.min_points) + "); is gripper_width right?");
  }
  return RegisterClouds(held, input.scene, registration, cache);
}

}  // namespace adpro
