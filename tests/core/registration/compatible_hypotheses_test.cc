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
