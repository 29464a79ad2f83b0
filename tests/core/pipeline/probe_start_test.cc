#include "adpro/pipeline/probe_start.h"

#include <gtest/gtest.h>

namespace adpro {
namespace {

TEST(ProbeStartTest, SceneAroundKeepsTheBoxAndItsMargin) {
  PointCloud placed;
  placed.points = {{0.f, 0.f, 0.f}, {0.1f, 0.05f, 0.02f}};
  PointCloud scene;
  scene.points = {{0.05f, 0.02f, 0.01f},    // inside the box
                  {-0.02f, 0.f, 0.f},       // within the margin
                  {0.125f, 0.05f, 0.02f},   // within it on the other side
                  {0.2f, 0.f, 0.f},         // beyond it in x
                  {0.05f, 0.02f, 0.06f}};   // beyond it in z
  const PointCloud around = SceneAround(scene, placed, 0.03);
  ASSERT_EQ(around.size(), 3u);
  EXPECT_EQ(around.points[0], scene.points[0]);
  EXPECT_EQ(around.points[1], scene.points[1]);
  EXPECT_EQ(around.points[2], scene.points[2]);
  EXPECT_EQ(SceneAround(scene, PointCloud{}, 0.03).size(), 0u);
}

TEST(ProbeStartTest, SceneNearIsHorizontal) {
  PointCloud scene;
  scene.points = {{0.05f, 0.f, 0.5f}, {0.f, 0.09f, -0.2f}, {0.08f, 0.08f, 0.f}};
  const PointCloud near = SceneNear(scene, Eigen::Vector3d(0, 0, 0.1), 0.1);
  ASSERT_EQ(near.size(), 2u);
  EXPECT_EQ(near.points[0], scene.points[0]);
  EXPECT_EQ(near.points[1], scene.points[1]);
}

TEST(ProbeStartTest, ABadValueNamesTheField) {
  ProbeStartOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.crop_margin_m = 0.0;
  EXPECT_NE(o.Validate().message().find("probe_start.crop_margin_m"), std::string::npos);
  o = ProbeStartOptions{};
  o.min_fitness = 1.5;
  EXPECT_NE(o.Validate().message().find("probe_start.min_fitness"), std::string::npos);
  o = ProbeStartOptions{};
  o.search_radius_m = -0.1;
  EXPECT_NE(o.Validate().message().find("probe_start.search_radius_m"), std::string::npos);
  o = ProbeStartOptions{};
  o.search_min_fitness = 2.0;
  EXPECT_NE(o.Validate().message().find("probe_start.search_min_fitness"), std::string::npos);
}

}  // namespace
}  // namespace adpro
