// A picture of one answer, for the engineer who wants to see where an action puts the
// gripper rather than read seven numbers: the scene, the gripper where it is and the gripper
// where the action puts it, as one coloured PLY file (adpro/cloud/ply_io.h) that
// CloudCompare, Open3D and pcl_viewer open; bench/render_episode.py draws it as a PNG.
//
// Frames. The request's gripper cloud is in world frame, taken with the gripper at
// world_T_gripper_current (idl/adpro.idl; core/task builds it so). An action's pose is the
// absolute world_T_gripper it commands, not a step from the current pose. The gripper cloud
// moved to an action is therefore
//     p_action = world_T_gripper_action * inverse(world_T_gripper_current) * p_current,
// the same map the server's observation guidance applies (core/diffusion/chamfer_guidance).
#pragma once

#include <string>
#include <vector>

#include "adpro/cloud/ply_io.h"
#include "adpro/geometry/pose.h"
#include "adpro/msg/adpro.h"
#include "adpro/status.h"

namespace adpro::client {

// The parts' colours, in this order in the file (docs/pictures.md and
// bench/render_episode.py tell the parts apart by them).
inline constexpr Rgb kSceneColor{150, 150, 150};           // grey
inline constexpr Rgb kCurrentGripperColor{40, 90, 230};    // blue
inline constexpr Rgb kActionGripperColor{20, 170, 60};     // green

// The parts' names, in the same order (the controller's sidecar lists them so).
inline constexpr const char* kScenePictureParts[] = {"scene", "gripper_current", "gripper_action"};

struct ScenePictureInput {
  PointCloud scene;    // world frame
  PointCloud gripper;  // world frame, gripper at world_T_gripper_current (fingers, palm, held object)
  Pose world_T_gripper_current;
  Pose world_T_gripper_action;  // where the action puts the gripper
};

// Scene (grey), gripper as it is (blue), gripper moved to the action (green).
std::vector<ColoredCloud> ComposeScenePicture(const ScenePictureInput& input);

// The pose a picture shows of a reply's trajectory: its last action. The actions are the
// trajectory from the current pose to the place keypose (with a horizon > 1 the server
// starts them on the geodesic from the current pose to the target, docs/policy.md), so the
// last is where the gripper lets go. InvalidArgument when the reply has no action or the
// pose is not a valid one.
StatusOr<Pose> TargetActionPose(const msg::DenoiseReply& reply);

// ComposeScenePicture written to `path` (WriteColoredPly's errors).
Status SaveScenePicture(const std::string& path, const ScenePictureInput& input);

}  // namespace adpro::client
