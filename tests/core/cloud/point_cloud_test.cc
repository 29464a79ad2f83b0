#include "adpro/cloud/point_cloud.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace adpro {
namespace {

TEST(PointCloudTest, TransformedCloudMapsEveryPointByTheTransform) {
  PointCloud cloud;
  cloud.points = {{1.f, 0.f, 0.f}, {0.f, 2.f, -1.f}};
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.topRightCorner<3, 1>() = Eigen::Vector3d(0.5, 0.0, 1.0);
  const PointCloud moved = TransformedCloud(cloud, t);
  ASSERT_EQ(moved.size(), 2u);
  EXPECT_TRUE(moved.points[0].isApprox(Eigen::Vector3f(0.5f, 1.f, 1.f), 1e-6f)) << moved.points[0].transpose();
  EXPECT_TRUE(moved.points[1].isApprox(Eigen::Vector3f(-1.5f, 0.f, 0.f), 1e-6f)) << moved.points[1].transpose();
  EXPECT_TRUE(TransformedCloud(PointCloud{}, t).empty());
}

}  // namespace
}  // namespace adpro
