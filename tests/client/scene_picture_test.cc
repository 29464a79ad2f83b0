#include "scene_picture.h"

#include <cmath>
#include <iterator>
#include <limits>

#include <gtest/gtest.h>

#include "adpro/task/place_twin.h"

namespace adpro::client {
namespace {

task::Episode TestEpisode() {
  auto e = task::GeneratePlaceTwin({}, task::SplitSeeds(task::Split::kTest).begin + 3);
  EXPECT_TRUE(e.ok()) << e.status().ToString();
  return *e;
}

// Root mean square distance from each point of `from` to its nearest point of `to` (m).
double OneSidedRms(const PointCloud& from, const PointCloud& to) {
  double sum = 0;
  for (const Eigen::Vector3f& p : from.points) {
    float best = std::numeric_limits<float>::max();
    for (const Eigen::Vector3f& q : to.points) best = std::min(best, (p - q).squaredNorm());
    sum += best;
  }
  return std::sqrt(sum / static_cast<double>(from.size()));
}

TEST(ScenePictureTest, ThreePartsInOrderWithTheirColours) {
  const task::Episode e = TestEpisode();
  const auto parts = ComposeScenePicture({e.scene, e.gripper, e.world_T_gripper_current, e.world_T_gripper_target});
  ASSERT_EQ(parts.size(), 3u);
  ASSERT_EQ(std::size(kScenePictureParts), parts.size());
  EXPECT_EQ(parts[0].cloud.points, e.scene.points);
  EXPECT_EQ(parts[1].cloud.points, e.gripper.points);
  EXPECT_EQ(parts[2].cloud.size(), e.gripper.size());
  const Rgb expected[] = {kSceneColor, kCurrentGripperColor, kActionGripperColor};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(parts[i].color.red, expected[i].red) << "part " << i;
    EXPECT_EQ(parts[i].color.green, expected[i].green) << "part " << i;
    EXPECT_EQ(parts[i].color.blue, expected[i].blue) << "part " << i;
  }
}

TEST(ScenePictureTest, TheActionAtTheCurrentPoseLeavesTheGripperWhereItIs) {
  const task::Episode e = TestEpisode();
  const auto parts = ComposeScenePicture({e.scene, e.gripper, e.world_T_gripper_current, e.world_T_gripper_current});
  for (std::size_t i = 0; i < e.gripper.size(); ++i) {
    EXPECT_LT((parts[2].cloud.points[i] - e.gripper.points[i]).norm(), 1e-6f) << "point " << i;
  }
}

// The frame convention: the world-frame gripper cloud moved to the ground-truth action
// carries the held object onto the instructed twin; 1 cm off, visibly not.
TEST(ScenePictureTest, TheGroundTruthActionLaysTheHeldObjectOnTheTwin) {
  const task::Episode e = TestEpisode();
  const PointCloud twin = task::TargetTwin(e);
  const auto at_target = ComposeScenePicture({e.scene, e.gripper, e.world_T_gripper_current, e.world_T_gripper_target});
  Pose off = e.world_T_gripper_target;
  off.position.x() += 0.01;
  const auto at_off = ComposeScenePicture({e.scene, e.gripper, e.world_T_gripper_current, off});
  const double on = OneSidedRms(twin, at_target[2].cloud);
  const double beside = OneSidedRms(twin, at_off[2].cloud);
  EXPECT_LT(on, 0.004);
  EXPECT_GT(beside, 1.5 * on);
  EXPECT_GT(OneSidedRms(twin, e.gripper), 0.05);  // the current pose is far above the table
}

TEST(ScenePictureTest, ThePictureShowsTheLastActionOfTheTrajectory) {
  msg::DenoiseReply reply;
  EXPECT_EQ(TargetActionPose(reply).status().code(), StatusCode::kInvalidArgument);
  for (double x : {0.1, 0.2, 0.3}) {
    msg::Action a;
    a.pose().position({x, 0.0, 0.05});
    a.pose().orientation_xyzw({0.0, 0.0, 0.0, 1.0});
    reply.actions().push_back(a);
  }
  auto pose = TargetActionPose(reply);
  ASSERT_TRUE(pose.ok()) << pose.status().ToString();
  EXPECT_DOUBLE_EQ(pose->position.x(), 0.3);
  reply.actions().back().pose().orientation_xyzw({0.0, 0.0, 0.0, 0.5});
  EXPECT_EQ(TargetActionPose(reply).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace adpro::client
