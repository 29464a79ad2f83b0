#include "adpro/registration/compatible_hypotheses.h"

#include <random>

#include <gtest/gtest.h>

#include "registration_test_util.h"

namespace adpro {
namespace {

struct Scene {
  CloudFeatures source, target;
  Eigen::Matrix4d gt;
};

Scene MakeScene(std::uint64_t seed) {
  const PointCloud source = test::AsymmetricShape(2000, seed);
  Scene s;
  s.gt = test::MakeTransform(2.0, {1, -2, 0.5}, {0.3, 0.1, -0.2});
  auto sf = ComputeFeatures(source, FeatureOptions{});
  auto tf = ComputeFeatures(test::Transformed(source, s.gt), FeatureOptions{});
  EXPECT_TRUE(sf.ok() && tf.ok());
  s.source = std::move(sf).value();
  s.target = std::move(tf).value();
  return s;
}

// `true_count` correct matches (i, i) hidden among `false_count` random ones.
std::vector<Correspondence> Haystack(std::size_t n, int true_count, int false_count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Correspondence> m;
  for (int k = 0; k < true_count; ++k) {
    const auto i = static_cast<std::uint32_t>(UniformIndex(rng, n));
    m.push_back({i, i});
  }
  for (int k = 0; k < false_count; ++k) {
    m.push_back({static_cast<std::uint32_t>(UniformIndex(rng, n)), static_cast<std::uint32_t>(UniformIndex(rng, n))});
  }
  std::shuffle(m.begin(), m.end(), rng);
  return m;
}

TEST(CompatibleHypothesesTest, FindsTheTruthWhenThreePercentOfTheMatchesAreRight) {
  // B1's flipped scene crops have 2-3% true mutual matches: too few for the tuple test to
  // draw all-true triples, enough for their mutual compatibility to stand out.
  const Scene s = MakeScene(11);
  const auto matches = Haystack(s.source.size(), 30, 970, 5);
  const auto hypotheses = CompatibleHypotheses(s.source, s.target, matches, CompatibleHypothesesOptions{});
  ASSERT_FALSE(hypotheses.empty());
  EXPECT_LT(test::RotationErrorDeg(hypotheses[0].target_T_source, s.gt), 2.0);
  EXPECT_LT(test::TranslationError(hypotheses[0].target_T_source, s.gt), 0.004);
  EXPECT_GE(hypotheses[0].agreeing_matches, 25u);
  EXPECT_LT(hypotheses[0].agreeing_matches, 60u);  // chance agreements stay few
  // With the truth already in hand, only other answers come back.
  const auto others = CompatibleHypotheses(s.source, s.target, matches, CompatibleHypothesesOptions{}, &s.gt);
  for (const auto& h : others) EXPECT_GE(test::RotationErrorDeg(h.target_T_source, s.gt), 10.0);
}

TEST(CompatibleHypothesesTest, ReturnsDistinctAnswersBestFirstAndAtMostTheLimit) {
  const Scene s = MakeScene(12);
  const auto matches = Haystack(s.source.size(), 40, 960, 6);
  CompatibleHypothesesOptions options;
  options.max_hypotheses = 3;
  const auto hypotheses = CompatibleHypotheses(s.source, s.target, matches, options);
  ASSERT_FALSE(hypotheses.empty());
  EXPECT_LE(hypotheses.size(), 3u);
  for (std::size_t a = 0; a < hypotheses.size(); ++a) {
    if (a > 0) {
      EXPECT_LE(hypotheses[a].agreeing_matches, hypotheses[a - 1].agreeing_matches);
    }
    for (std::size_t b = a + 1; b < hypotheses.size(); ++b) {
      EXPECT_GE(test::RotationErrorDeg(hypotheses[a].target_T_source, hypotheses[b].target_T_source),
                options.distinct_rotation_deg);
    }
  }
}

TEST(CompatibleHypothesesTest, SameInputSameAnswers) {
  const Scene s = MakeScene(13);
  const auto matches = Haystack(s.source.size(), 60, 2400, 7);  // above max_matches: the subset is seeded
  const auto a = CompatibleHypotheses(s.source, s.target, matches, CompatibleHypothesesOptions{});
  const auto b = CompatibleHypotheses(s.source, s.target, matches, CompatibleHypothesesOptions{});
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].target_T_source, b[k].target_T_source);
  EXPECT_LT(test::RotationErrorDeg(a[0].target_T_source, s.gt), 2.0);
  // Scoring on several threads, against a tree the caller built, changes nothing.
  CompatibleHypothesesOptions threaded;
  threaded.threads = 3;
  const PointKdTree tree(s.target.cloud);
  const auto c = CompatibleHypotheses(s.source, s.target, matches, threaded, nullptr, &tree);
  ASSERT_EQ(a.size(), c.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].target_T_source, c[k].target_T_source);
    EXPECT_EQ(a[k].coarse_fitness, c[k].coarse_fitness);
    EXPECT_EQ(a[k].agreeing_matches, c[k].agreeing_matches);
  }
}

TEST(CompatibleHypothesesTest, RanksByHowWellTheCloudsFitNotByHowManyMatchesAgree) {
  // The target holds the source twice: whole at the true pose, and its half with x < 0 at a
  // second pose. 80 matches point at the half copy, 30 at the whole one: by support the
  // half copy wins; by fitness (all of the source against half of it) the whole one.
  const PointCloud shape = test::AsymmetricShape(2000, 15);
  const Eigen::Matrix4d truth = test::MakeTransform(0.7, {0, 0, 1}, {0.05, 0.0, 0.0});
  const Eigen::Matrix4d other = test::MakeTransform(2.5, {1, 1, 0}, {0.6, 0.4, 0.2});
  PointCloud target = test::Transformed(shape, truth);
  std::vector<std::uint32_t> half_copy_of;  // target index of source point i's half copy
  const PointCloud moved = test::Transformed(shape, other);
  std::vector<std::uint32_t> half_sources;
  for (std::uint32_t i = 0; i < shape.size(); ++i) {
    if (shape.points[i].x() < 0.f) {
      half_sources.push_back(i);
      half_copy_of.push_back(static_cast<std::uint32_t>(target.size()));
      target.points.push_back(moved.points[i]);
    }
  }
  auto sf = ComputeFeatures(shape, FeatureOptions{});
  auto tf = ComputeFeatures(target, FeatureOptions{});
  ASSERT_TRUE(sf.ok() && tf.ok());
  std::mt19937_64 rng(9);
  std::vector<Correspondence> matches;
  for (int k = 0; k < 30; ++k) {
    const auto i = static_cast<std::uint32_t>(UniformIndex(rng, shape.size()));
    matches.push_back({i, i});
  }
  for (int k = 0; k < 80; ++k) {
    const std::size_t h = UniformIndex(rng, half_sources.size());
    matches.push_back({half_sources[h], half_copy_of[h]});
  }
  for (int k = 0; k < 900; ++k) {
    matches.push_back({static_cast<std::uint32_t>(UniformIndex(rng, shape.size())),
                       static_cast<std::uint32_t>(UniformIndex(rng, target.size()))});
  }
  std::shuffle(matches.begin(), matches.end(), rng);
  const auto ranked = CompatibleHypotheses(*sf, *tf, matches, CompatibleHypothesesOptions{});
  ASSERT_GE(ranked.size(), 2u);
  EXPECT_LT(test::RotationErrorDeg(ranked[0].target_T_source, truth), 2.0);
  EXPECT_GT(ranked[0].coarse_fitness, 0.9);
  CompatibleHypothesesOptions by_support;
  by_support.score_points = 0;
  const auto supported = CompatibleHypotheses(*sf, *tf, matches, by_support);
  ASSERT_FALSE(supported.empty());
  EXPECT_LT(test::RotationErrorDeg(supported[0].target_T_source, other), 2.0);
  EXPECT_GT(supported[0].agreeing_matches, ranked[0].agreeing_matches);
}

TEST(CompatibleHypothesesTest, TooFewMatchesOrBadOptionsGiveNothing) {
  const Scene s = MakeScene(14);
  EXPECT_TRUE(CompatibleHypotheses(s.source, s.target, {{0, 0}, {1, 1}}, CompatibleHypothesesOptions{}).empty());
  CompatibleHypothesesOptions bad;
  bad.distance_tolerance_voxels = 0.0;
  const Status status = bad.Validate();
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("distance_tolerance_voxels"), std::string::npos) << status.message();
  EXPECT_TRUE(CompatibleHypotheses(s.source, s.target, Haystack(s.source.size(), 30, 100, 8), bad).empty());
}

}  // namespace
}  // namespace adpro
