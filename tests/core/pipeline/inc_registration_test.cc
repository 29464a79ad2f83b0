#include "adpro/pipeline/inc_registration.h"

#include <cmath>

#include <gtest/gtest.h>

#include "adpro/pipeline/policy.h"
#include "adpro/task/place_twin.h"

namespace adpro {
namespace {

constexpr double kOpening = 0.06;

// Points on a grid of the box [lo, hi] (gripper frame), moved to world by `world_T_gripper`.
void AddBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Pose& world_T_gripper, PointCloud* out) {
  for (int i = 0; i <= 4; ++i) {
    for (int j = 0; j <= 4; ++j) {
      for (int k = 0; k <= 4; ++k) {
        const Eigen::Vector3d g = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(i, j, k) / 4.0);
        out->points.push_back(world_T_gripper.Apply(g).cast<float>());
      }
    }
  }
}

TEST(IncRegistrationTest, SelfFilterKeepsExactlyTheHeldObject) {
  const Pose world_T_gripper = Pose::FromRotationTranslation(
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.4).normalized()).toRotationMatrix(), {0.5, -0.1, 0.3});
  PointCloud object, gripper;
  // The held object: inside the opening, from below the fingertips up to just under the palm.
  AddBox({-0.02, -0.029, -0.06}, {0.02, 0.029, 0.028}, world_T_gripper, &object);
  gripper = object;
  AddBox({-0.01, 0.03, -0.03}, {0.01, 0.04, 0.03}, world_T_gripper, &gripper);     // left finger
  AddBox({-0.01, -0.04, -0.03}, {0.01, -0.03, 0.03}, world_T_gripper, &gripper);   // right finger
  AddBox({-0.015, -0.04, 0.03}, {0.015, 0.04, 0.05}, world_T_gripper, &gripper);   // palm
  GripperSelfFilter filter;
  filter.enabled = true;
  const PointCloud held = HeldObjectPoints(gripper, world_T_gripper, kOpening, filter);
  ASSERT_EQ(held.size(), object.size());
  for (std::size_t i = 0; i < held.size(); ++i) EXPECT_EQ(held.points[i], object.points[i]);
  filter.enabled = false;
  EXPECT_EQ(HeldObjectPoints(gripper, world_T_gripper, kOpening, filter).size(), gripper.size());
}

TEST(IncRegistrationTest, AFilterThatLeavesTooLittleIsAnErrorNamingIt) {
  auto episode = task::GeneratePlaceTwin({}, 1'000'001);
  ASSERT_TRUE(episode.ok());
  PolicyInput input{episode->gripper, episode->scene, episode->instruction, episode->world_T_gripper_current,
                    /*gripper_width_m=*/0.0};
  PolicyOptions options;
  options.inc_self_filter.enabled = true;
  const auto r = RegisterForInc(input, options);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("inc_self_filter"), std::string::npos) << r.status().message();
  options.inc_self_filter.margin_m = -1.0;
  EXPECT_NE(options.Validate(100).message().find("margin_m"), std::string::npos);
}

// Validation episode 1 (copies = 1): registering the held object with object-scale radii
// finds the twin, from fewer points than the whole gripper cloud. (Whether the whole cloud
// also would is episode by episode; docs/policy.md measures the self-filter's worth.)
TEST(IncRegistrationTest, RegisteringTheHeldObjectFindsTheTwin) {
  auto episode = task::GeneratePlaceTwin({}, 1'000'001);
  ASSERT_TRUE(episode.ok());
  const PolicyInput input{episode->gripper, episode->scene, episode->instruction, episode->world_T_gripper_current,
                          episode->gripper_width_current_m};
  PolicyOptions options;
  options.seed = episode->seed + 1;  // as adpro-eval seeds it
  options.inc_self_filter.enabled = true;
  options.registration.features.normal_radius_m = 0.012;
  options.registration.features.feature_radius_m = 0.03;
  const auto held = RegisterForInc(input, options);
  ASSERT_TRUE(held.ok()) << held.status().ToString();
  const auto placed = task::EvaluatePlacement(
      *episode, Pose::FromMatrix(held->target_T_source) * input.world_T_gripper_current);
  EXPECT_TRUE(placed.success) << placed.position_error_m << " m, " << placed.rotation_error_rad << " rad";
  EXPECT_LT(held->source_points, episode->gripper.size());
}

}  // namespace
}  // namespace adpro
