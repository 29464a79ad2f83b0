#include "adpro/registration/refine.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/cloud/kdtree.h"
#include "alignment_score.h"
#include "registration_test_util.h"

namespace adpro {
namespace {

TEST(RefineTest, ConvergesFromAFewDegreesOff) {
  const PointCloud shape = test::AsymmetricShape(4000, 1);
  const Eigen::Matrix4d gt = test::MakeTransform(0.8, {1, 1, 0}, {0.2, 0.1, -0.05});
  // Independent samples of the same surface, as two scans would be.
  const PointCloud source = test::AsymmetricShape(3000, 2);
  const PointCloud target = test::Transformed(shape, gt);
  const auto features = ComputeFeatures(target, FeatureOptions{});
  ASSERT_TRUE(features.ok());
  const Eigen::Matrix4d start = test::MakeTransform(0.06, {0, 1, 1}, {0.004, -0.003, 0.002}) * gt;
  ASSERT_GT(test::RotationErrorDeg(start, gt), 3.0);
  const auto r = RefineAlignment(source, *features, start, RefineOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(test::RotationErrorDeg(r->target_T_source, gt), 0.3);
  EXPECT_LT(test::TranslationError(r->target_T_source, gt), 1e-3);
  // Independent samples: most source points lie within one voxel of a target point.
  EXPECT_GT(r->fitness, 0.85);
  EXPECT_LT(r->inlier_rmse_m, 2e-3);
  EXPECT_GT(r->point_to_plane, r->correspondences / 2);
}

TEST(RefineTest, ASharedTargetGivesTheSameAnswerAsOneBuiltPerCall) {
  const PointCloud shape = test::AsymmetricShape(3000, 5);
  const Eigen::Matrix4d gt = test::MakeTransform(0.5, {0, 1, 1}, {0.1, 0.0, 0.05});
  const auto source = ComputeFeatures(test::AsymmetricShape(2500, 6), FeatureOptions{});
  const auto target = ComputeFeatures(test::Transformed(shape, gt), FeatureOptions{});
  ASSERT_TRUE(source.ok() && target.ok());
  const RefinementTarget shared(*target);
  for (double angle : {0.03, 0.08}) {
    const Eigen::Matrix4d start = test::MakeTransform(angle, {1, 0, 1}, {0.003, 0.002, -0.001}) * gt;
    const auto once = RefineAlignment(*source, *target, start, RefineOptions{});
    const auto reused = RefineAlignment(*source, shared, start, RefineOptions{});
    ASSERT_TRUE(once.ok() && reused.ok());
    EXPECT_EQ(once->target_T_source, reused->target_T_source);
    EXPECT_EQ(once->fitness, reused->fitness);
  }
}

// The correspondence search runs on any number of threads; the pairs stay in the source
// points' order, so the answer is the same to the bit.
TEST(RefineTest, TheCorrespondenceSearchsThreadCountChangesNoBit) {
  const PointCloud shape = test::AsymmetricShape(3000, 7);
  const Eigen::Matrix4d gt = test::MakeTransform(0.4, {1, 1, 0}, {0.05, 0.02, 0.0});
  const auto source = ComputeFeatures(test::AsymmetricShape(2500, 8), FeatureOptions{});
  const auto target = ComputeFeatures(test::Transformed(shape, gt), FeatureOptions{});
  ASSERT_TRUE(source.ok() && target.ok());
  const Eigen::Matrix4d start = test::MakeTransform(0.06, {0, 1, 1}, {0.002, -0.003, 0.001}) * gt;
  RefineOptions one;
  one.threads = 1;
  const auto reference = RefineAlignment(*source, *target, start, one);
  ASSERT_TRUE(reference.ok());
  for (int threads : {2, 3}) {
    RefineOptions many = one;
    many.threads = threads;
    const auto r = RefineAlignment(*source, *target, start, many);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->target_T_source, reference->target_T_source) << threads << " threads";
    EXPECT_EQ(r->fitness, reference->fitness);
    EXPECT_EQ(r->correspondences, reference->correspondences);
    EXPECT_EQ(r->point_to_plane, reference->point_to_plane);
  }
}

TEST(RefineTest, TooFarOffIsAnErrorNamingTheCause) {
  const PointCloud shape = test::AsymmetricShape(2000, 3);
  const auto features = ComputeFeatures(shape, FeatureOptions{});
  ASSERT_TRUE(features.ok());
  const Eigen::Matrix4d far = test::MakeTransform(0.0, {0, 0, 1}, {5.0, 0.0, 0.0});
  const auto r = RefineAlignment(shape, *features, far, RefineOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("too far off"), std::string::npos);
}

TEST(RefineTest, ScoreIsOneAtTheTruthAndLowerElsewhere) {
  const PointCloud shape = test::AsymmetricShape(2000, 4);
  double fitness = 0, rmse = 1;
  ScoreAlignment(shape, shape, Eigen::Matrix4d::Identity(), 1e-4, &fitness, &rmse);
  EXPECT_DOUBLE_EQ(fitness, 1.0);
  EXPECT_DOUBLE_EQ(rmse, 0.0);
  ScoreAlignment(shape, shape, test::MakeTransform(0.3, {0, 0, 1}, {0, 0, 0}), 1e-3, &fitness, &rmse);
  EXPECT_LT(fitness, 0.5);
}

// The refinement hands the score its last correspondences as hints. A hint only bounds each
// search, so any hint (good, random, out of range, none) gives the same bits.
TEST(RefineTest, HintsLeaveTheScoreUnchanged) {
  const PointCloud source = test::AsymmetricShape(1500, 7);
  const PointCloud target = test::AsymmetricShape(2000, 8);
  const PointKdTree tree(target);
  std::mt19937 rng(3);
  for (double angle : {0.0, 0.02, 0.2}) {
    const Eigen::Matrix4d pose = test::MakeTransform(angle, {1, 2, 0}, {0.002, -0.001, 0.0});
    for (double inlier : {1e-3, 4e-3, 1.0}) {
      double fitness = -1, rmse = -1;
      internal::ScoreWithTree(source, tree, pose, inlier, &fitness, &rmse);
      ASSERT_GT(fitness, 0.0);
      // Good hints: each point's nearest target point at a nearby pose.
      const Eigen::Matrix4d near = test::MakeTransform(0.01, {0, 1, 1}, {0.001, 0, 0}) * pose;
      std::vector<std::uint32_t> good(source.size()), random(source.size()), mixed(source.size());
      for (std::size_t i = 0; i < source.size(); ++i) {
        const Eigen::Vector3f moved = (near.topLeftCorner<3, 3>() * source.points[i].cast<double>() +
                                       near.topRightCorner<3, 1>()).cast<float>();
        good[i] = tree.Nearest1(moved).index;
        random[i] = static_cast<std::uint32_t>(rng() % target.size());
        mixed[i] = i % 3 == 0 ? internal::kNoHint : i % 3 == 1 ? static_cast<std::uint32_t>(target.size() + i) : good[i];
      }
      for (const auto* hints : {&good, &random, &mixed}) {
        double hinted_fitness = -1, hinted_rmse = -1;
        internal::ScoreWithTree(source, tree, pose, inlier, &hinted_fitness, &hinted_rmse, *hints);
        EXPECT_EQ(hinted_fitness, fitness) << "angle " << angle << " inlier " << inlier;
        EXPECT_EQ(hinted_rmse, rmse) << "angle " << angle << " inlier " << inlier;
      }
    }
  }
}

}  // namespace
}  // namespace adpro
