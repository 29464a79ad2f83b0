#include "scene_picture.h"

namespace adpro::client {

std::vector<ColoredCloud> ComposeScenePicture(const ScenePictureInput& input) {
  // The gripper cloud is rigid with the gripper: back into the gripper frame, then out at
  // the action's pose (a world-to-world motion).
  const Pose gripper_motion = input.world_T_gripper_action * input.world_T_gripper_current.Inverse();
  PointCloud moved;
  moved.points.reserve(input.gripper.size());
  for (const Eigen::Vector3f& p : input.gripper.points) {
    moved.points.push_back(gripper_motion.Apply(p.cast<double>()).cast<float>());
  }
  return {{input.scene, kSceneColor}, {input.gripper, kCurrentGripperColor}, {std::move(moved), kActionGripperColor}};
}

StatusOr<Pose> TargetActionPose(const msg::DenoiseReply& reply) {
  if (reply.actions().empty()) return InvalidArgument("the reply has no action to picture");
  const msg::Pose& p = reply.actions().back().pose();
  return PoseFromWire(p.position(), p.orientation_xyzw(), "actions[last].pose");
}

Status SaveScenePicture(const std::string& path, const ScenePictureInput& input) {
  return WriteColoredPly(path, ComposeScenePicture(input));
}

}  // namespace adpro::client
