#include "adpro/cloud/cloud_validation.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace adpro {
namespace {

bool Contains(const Status& s, const std::string& text) {
  return s.message().find(text) != std::string::npos;
}

TEST(CloudValidationTest, AcceptsAWellFormedCloud) {
  std::vector<float> xyz = {0.f, 0.f, 0.f, 0.1f, 0.2f, 0.3f};
  EXPECT_TRUE(ValidateXyz(xyz, CloudLimits{}, "scene_cloud").ok());
  EXPECT_TRUE(ValidateCloud(CloudFromXyz(xyz), CloudLimits{}, "scene_cloud").ok());
}

TEST(CloudValidationTest, RejectsLengthNotAMultipleOfThree) {
  const Status s = ValidateXyz({1.f, 2.f, 3.f, 4.f}, CloudLimits{}, "gripper_cloud");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(s, "gripper_cloud")) << s.message();
  EXPECT_TRUE(Contains(s, "multiple of 3")) << s.message();
}

TEST(CloudValidationTest, RejectsEmptyAndTooLargeNamingTheLimit) {
  CloudLimits limits;
  limits.max_points = 2;
  const Status empty = ValidateXyz({}, limits, "scene_cloud");
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(Contains(empty, "need at least 1")) << empty.message();

  const Status big = ValidateXyz(std::vector<float>(9, 0.f), limits, "scene_cloud");
  ASSERT_FALSE(big.ok());
  EXPECT_TRUE(Contains(big, "3 points exceeds the limit of 2")) << big.message();
}

TEST(CloudValidationTest, RejectsNanInfAndAbsurdCoordinatesNamingThePoint) {
  std::vector<float> xyz(12, 0.f);
  xyz[7] = std::numeric_limits<float>::quiet_NaN();  // point 2, y
  Status s = ValidateXyz(xyz, CloudLimits{}, "scene_cloud");
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s, "point 2 has a non-finite y")) << s.message();

  xyz[7] = 0.f;
  xyz[11] = -std::numeric_limits<float>::infinity();  // point 3, z
  s = ValidateXyz(xyz, CloudLimits{}, "scene_cloud");
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s, "point 3 has a non-finite z")) << s.message();

  xyz[11] = 1e6f;
  s = ValidateCloud(CloudFromXyz(xyz), CloudLimits{}, "scene_cloud");
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s, "beyond the limit of 1000")) << s.message();
}

TEST(CloudValidationTest, CloudHelpers) {
  const PointCloud c = CloudFromXyz({0.f, 0.f, 0.f, 3.f, 4.f, 0.f});
  EXPECT_EQ(XyzFromCloud(c), (std::vector<float>{0.f, 0.f, 0.f, 3.f, 4.f, 0.f}));
  EXPECT_DOUBLE_EQ(BoundingBoxDiagonal(c), 5.0);
  EXPECT_LT((Centroid(c) - Eigen::Vector3d(1.5, 2.0, 0.0)).norm(), 1e-12);
}

}  // namespace
}  // namespace adpro
