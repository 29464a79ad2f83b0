#include "adpro/registration/fgr.h"

#include <random>

#include <gtest/gtest.h>

#include "registration_test_util.h"

namespace adpro {
namespace {

TEST(FgrTest, RecoversAKnownTransformFromExactCorrespondences) {
  const PointCloud source = test::AsymmetricShape(1000, 1);
  const Eigen::Matrix4d gt = test::MakeTransform(2.5, {1, 2, 3}, {0.3, -0.2, 0.5});
  const PointCloud target = test::Transformed(source, gt);
  std::vector<Correspondence> c;
  for (std::uint32_t i = 0; i < 1000; ++i) c.push_back({i, i});
  const auto r = OptimizeFgr(source, target, c, FgrOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(test::RotationErrorDeg(r->target_T_source, gt), 1e-4);
  EXPECT_LT(test::TranslationError(r->target_T_source, gt), 1e-6);
  EXPECT_NEAR(r->inlier_fraction, 1.0, 1e-12);
  EXPECT_EQ(r->iterations, 64);
}

TEST(FgrTest, IsRobustToHalfTheCorrespondencesBeingWrong) {
  const PointCloud source = test::AsymmetricShape(1000, 2);
  const Eigen::Matrix4d gt = test::MakeTransform(-1.2, {0, 1, 1}, {0.05, 0.4, 0.0});
  const PointCloud target = test::Transformed(source, gt);
  std::mt19937_64 rng(3);
  std::vector<Correspondence> c;
  for (std::uint32_t i = 0; i < 1000; ++i) {
    c.push_back({i, (i % 2 == 0) ? i : static_cast<std::uint32_t>(UniformIndex(rng, 1000))});
  }
  const auto r = OptimizeFgr(source, target, c, FgrOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_LT(test::RotationErrorDeg(r->target_T_source, gt), 0.5);
  EXPECT_NEAR(r->inlier_fraction, 0.5, 0.05);
}

TEST(FgrTest, TooFewCorrespondencesIsAnErrorNotAnIdentity) {
  const PointCloud source = test::AsymmetricShape(100, 4);
  std::vector<Correspondence> c = {{0, 0}, {1, 1}, {2, 2}};
  const auto r = OptimizeFgr(source, source, c, FgrOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("need at least 10"), std::string::npos);
}

TEST(FgrTest, CollinearCorrespondencesAreDegenerate) {
  PointCloud line;
  for (int i = 0; i < 50; ++i) line.points.emplace_back(0.01f * static_cast<float>(i), 0.f, 0.f);
  std::vector<Correspondence> c;
  for (std::uint32_t i = 0; i < 50; ++i) c.push_back({i, i});
  const auto r = OptimizeFgr(line, line, c, FgrOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
}

TEST(FgrTest, OptionsAreValidated) {
  FgrOptions o;
  o.iteration_number = 0;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
  o = FgrOptions{};
  o.tuple_scale = 1.5;
  EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace adpro
