// The registration INC starts from: the held object onto the scene.
//
// The gripper cloud a robot sends holds its own fingers and palm as well as the object it
// carries. Those match nothing in the scene, and in place-twin they are about 40% of the
// cloud. The robot knows its gripper's geometry, so a self-filter (as robots apply to
// their own links) drops them before the registration: in the gripper frame (origin
// between the fingertips, z towards the palm, fingers closing along y), points at or
// beyond the fingers' inner faces (|y| >= opening / 2 - margin_m) or at or above
// the palm's underside (z >= palm_underside_z_m - margin_m) are the gripper's. The margin
// sits between a surface and the object held against it, so sensor noise on either side
// falls the right way more often than not.
#pragma once

#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/pose.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/registration/registration.h"
#include "adpro/status.h"

namespace adpro {

struct PolicyInput;
struct PolicyOptions;

// The registration INC runs by default, for tabletop objects of 5-12 cm: 3072 points per
// cloud, radii 1.2 / 3 cm, at most 3 answers screened on 512 points in 5 rounds, the final
// refinement on 512 points in 8 rounds, and the rescue of a failed tuple test on. Chosen on
// place-twin's validation split for ADP-10's successes per millisecond (docs/registration.md);
// RegistrationOptions' own defaults stay generic (B1's scans of any scale).
RegistrationOptions TabletopIncRegistration();

struct GripperSelfFilter {
  bool enabled = false;
  double margin_m = 0.0005;
  double palm_underside_z_m = 0.03;

  Status Validate() const;
};

// The points of `gripper` (world frame, the gripper at world_T_gripper with the given
// inner opening) that are not the gripper's own.
PointCloud HeldObjectPoints(const PointCloud& gripper, const Pose& world_T_gripper, double opening_m,
                            const GripperSelfFilter& filter);

// The gripper pose a registration answer stands for: the gripper moved the way its cloud
// moves onto the scene.
Pose RegisteredGripperPose(const RegistrationResult& registration, const Pose& world_T_gripper_current);

// RegisterClouds(held object or whole gripper cloud, scene) with options.registration and
// options.seed. kFailedPrecondition when the self-filter leaves too few points.
StatusOr<RegistrationResult> RegisterForInc(const PolicyInput& input, const PolicyOptions& options,
                                            FeatureCache* cache = nullptr);

}  // namespace adpro
