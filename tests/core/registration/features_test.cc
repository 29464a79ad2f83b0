#include "adpro/registration/features.h"

#include <gtest/gtest.h>

#include "registration_test_util.h"

namespace adpro {
namespace {

FeatureOptions FixedRadii() {
  FeatureOptions o;
  o.normal_radius_m = 0.012;
  o.feature_radius_m = 0.025;
  o.threads = 2;
  return o;
}

TEST(FeaturesTest, AreInvariantUnderRigidMotion) {
  const PointCloud shape = test::AsymmetricShape(3000, 1);
  const PointCloud moved = test::Transformed(shape, test::MakeTransform(2.1, {1, -2, 0.5}, {0.4, 0.1, -0.3}));
  const auto a = ComputeFeatures(shape, FixedRadii());
  const auto b = ComputeFeatures(moved, FixedRadii());
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(a->fpfh.cols(), b->fpfh.cols());
  // Same points in the same order: per-point features agree up to float rounding in the
  // neighbour search and normals (a few points near a radius boundary may differ more).
  int close = 0;
  for (Eigen::Index i = 0; i < a->fpfh.cols(); ++i) {
    if ((a->fpfh.col(i) - b->fpfh.col(i)).norm() < 1e-2 * a->fpfh.col(i).norm() + 1e-3) ++close;
  }
  EXPECT_GT(close, 0.97 * static_cast<double>(a->fpfh.cols()));
  // The normals are consistently oriented: rotating one set gives the other.
  const Eigen::Matrix3f r = test::MakeTransform(2.1, {1, -2, 0.5}, {0.4, 0.1, -0.3}).topLeftCorner<3, 3>().cast<float>();
  int agree = 0;
  for (std::size_t i = 0; i < a->size(); ++i) agree += (r * a->normals[i]).dot(b->normals[i]) > 0.9f;
  EXPECT_GT(agree, static_cast<int>(0.97 * static_cast<double>(a->size())));
}

TEST(FeaturesTest, HistogramBlocksSumToTwoHundred) {
  // Each 11-bin block is the neighbours' normalized sum (100) plus the point's own SPFH (100).
  const auto f = ComputeFeatures(test::AsymmetricShape(2000, 2), FixedRadii());
  ASSERT_TRUE(f.ok());
  for (Eigen::Index i = 0; i < f->fpfh.cols(); i += 97) {
    if (!f->valid[static_cast<std::size_t>(i)]) continue;
    for (int b = 0; b < 3; ++b) EXPECT_NEAR(f->fpfh.col(i).segment<11>(11 * b).sum(), 200.f, 0.05f);
  }
}

TEST(FeaturesTest, RadiiDeriveFromTheScale) {
  const PointCloud small = test::AsymmetricShape(2000, 3);
  const PointCloud big = test::Transformed(small, Eigen::Matrix4d::Identity());
  PointCloud scaled;
  for (const auto& p : big.points) scaled.points.push_back(20.f * p);  // a 4 m "room"
  const auto fs = ComputeFeatures(small, FeatureOptions{});
  const auto fb = ComputeFeatures(scaled, FeatureOptions{});
  ASSERT_TRUE(fs.ok());
  ASSERT_TRUE(fb.ok());
  EXPECT_NEAR(fb->feature_radius_m / fs->feature_radius_m, 20.0, 0.5);
  EXPECT_GT(fs->ValidCount(), 1900u);
  EXPECT_GT(fb->ValidCount(), 1900u);
}

TEST(FeaturesTest, TooFewPointsIsAnError) {
  PointCloud two;
  two.points = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0)};
  const auto f = ComputeFeatures(two, FeatureOptions{});
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kFailedPrecondition);
  FeatureOptions bad;
  bad.max_feature_neighbors = 1;
  EXPECT_EQ(ComputeFeatures(test::AsymmetricShape(100, 1), bad).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace adpro
