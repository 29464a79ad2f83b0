#include "adpro/registration/registration.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "registration_test_util.h"

namespace adpro {
namespace {

RegistrationOptions TestOptions() {
  RegistrationOptions o;
  o.features.threads = 2;
  o.fgr.threads = 2;
  return o;
}

// A partial view: the points lying below a plane through the centroid, tilted by `axis`.
PointCloud Cut(const PointCloud& c, const Eigen::Vector3f& axis, float keep_offset) {
  const Eigen::Vector3f centre = Centroid(c).cast<float>();
  PointCloud out;
  for (const auto& p : c.points) {
    if ((p - centre).dot(axis.normalized()) < keep_offset) out.points.push_back(p);
  }
  return out;
}

TEST(RegistrationTest, RecoversAKnownTransformExactly) {
  const PointCloud source = test::AsymmetricShape(5000, 1);
  const Eigen::Matrix4d gt = test::MakeTransform(2.2, {1, -1, 2}, {0.5, -0.3, 0.8});
  const auto r = RegisterClouds(source, test::Transformed(source, gt), TestOptions());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(test::RotationErrorDeg(r->target_T_source, gt), 0.05);
  EXPECT_LT(test::TranslationError(r->target_T_source, gt), 2e-4);
  EXPECT_GT(r->fitness, 0.98);
  EXPECT_EQ(r->source_points, 4096u);
  EXPECT_TRUE(r->refined);
  EXPECT_GT(r->time_ms.total, 0.0);
}

TEST(RegistrationTest, HandlesNoisePartialOverlapAndOutliers) {
  // Two independent samples of the shape, each cut to a partial view, 1 mm noise, and 10%
  // random outliers in the target.
  const Eigen::Matrix4d gt = test::MakeTransform(-1.4, {0.3, 1, -0.2}, {-0.2, 0.6, 0.1});
  const PointCloud source = test::WithNoise(Cut(test::AsymmetricShape(8000, 2), {1, 0.3, 0}, 0.06f), 1e-3, 3);
  PointCloud target = test::WithNoise(Cut(test::AsymmetricShape(8000, 4), {-1, 0.2, 0}, 0.06f), 1e-3, 5);
  target = test::Transformed(target, gt);
  std::mt19937_64 rng(6);
  const std::size_t outliers = target.size() / 10;
  const Eigen::Vector3d centre = Centroid(target);
  for (std::size_t i = 0; i < outliers; ++i) {
    const Eigen::Vector3d p = centre + 0.15 * Eigen::Vector3d(2 * UniformUnit(rng) - 1, 2 * UniformUnit(rng) - 1,
                                                              2 * UniformUnit(rng) - 1);
    target.points.push_back(p.cast<float>());
  }
  const auto r = RegisterClouds(source, target, TestOptions());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(test::RotationErrorDeg(r->target_T_source, gt), 1.0);
  // Displacement of the source's centroid, the meaningful translation error.
  const Eigen::Vector3d c = Centroid(source);
  const Eigen::Vector3d moved_est = r->target_T_source.topLeftCorner<3, 3>() * c + r->target_T_source.topRightCorner<3, 1>();
  const Eigen::Vector3d moved_gt = gt.topLeftCorner<3, 3>() * c + gt.topRightCorner<3, 1>();
  EXPECT_LT((moved_est - moved_gt).norm(), 2e-3);
}

TEST(RegistrationTest, BunnyScansMatchPclGroundTruth) {
  // bun0 -> bun4, real range scans 45 degrees apart (PCL's test data and ground truth).
  Eigen::Matrix4d gt;
  gt << 0.825336, 0, -0.564642, 0.037267, 0, 1, 0, 0, 0.564642, 0, 0.825336, 0.038325, 0, 0, 0, 1;
  const PointCloud bun0 = test::LoadTestCloud("bun0.pcd");
  const PointCloud bun4 = test::LoadTestCloud("bun4.pcd");
  ASSERT_EQ(bun0.size(), 397u);
  const auto r = RegisterClouds(bun0, bun4, TestOptions());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(test::RotationErrorDeg(r->target_T_source, gt), 1.5);
  EXPECT_LT(test::TranslationError(r->target_T_source, gt), 2e-3);
  // FGR alone is coarser; the refinement must have improved on it.
  EXPECT_LE(test::RotationErrorDeg(r->target_T_source, gt), test::RotationErrorDeg(r->fgr.target_T_source, gt));
}

TEST(RegistrationTest, SameSeedSameResultOtherSeedOtherSample) {
  const PointCloud source = test::AsymmetricShape(9000, 7);
  const PointCloud target = test::Transformed(test::AsymmetricShape(9000, 8), test::MakeTransform(0.7, {0, 0, 1}, {0.1, 0, 0}));
  const auto a = RegisterClouds(source, target, TestOptions());
  const auto b = RegisterClouds(source, target, TestOptions());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->target_T_source, b->target_T_source);
  EXPECT_EQ(a->fgr.correspondences, b->fgr.correspondences);
  RegistrationOptions other = TestOptions();
  other.seed = 99;
  const auto c = RegisterClouds(source, target, other);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->target_T_source, c->target_T_source);
}

TEST(RegistrationTest, FeatureCacheReturnsIdenticalFeaturesAndIsHit) {
  FeatureCache cache;
  const PointCloud gripper = test::AsymmetricShape(6000, 9);
  const PointCloud scene_a = test::Transformed(test::AsymmetricShape(6000, 10), test::MakeTransform(0.5, {1, 0, 0}, {0, 0.1, 0}));
  const PointCloud scene_b = test::Transformed(test::AsymmetricShape(6000, 11), test::MakeTransform(-0.4, {0, 1, 0}, {0.2, 0, 0}));
  RegistrationOptions o = TestOptions();
  // Fixed radii: the derived ones depend on both clouds, which would change the key.
  o.features.normal_radius_m = 0.012;
  o.features.feature_radius_m = 0.02;
  const auto first = RegisterClouds(gripper, scene_a, o, &cache);
  ASSERT_TRUE(first.ok());
  EXPECT_FALSE(first->source_features_cached);
  EXPECT_EQ(cache.Stats().entries, 2u);
  const auto uncached = RegisterClouds(gripper, scene_b, o);
  const auto second = RegisterClouds(gripper, scene_b, o, &cache);
  ASSERT_TRUE(second.ok() && uncached.ok());
  EXPECT_TRUE(second->source_features_cached);
  EXPECT_FALSE(second->target_features_cached);
  EXPECT_EQ(cache.Stats().hits, 1u);
  // Reusing cached features changes nothing.
  EXPECT_EQ(second->target_T_source, uncached->target_T_source);
}

// RefineRegistration refines the alignment it is given, nothing else: from near the truth it
// lands on RegisterClouds' answer; from half a turn away it stays there (it is local); with
// the features cached by a registration of the same clouds it gives the same answer as
// without them.
TEST(RegistrationTest, RefineRegistrationRefinesTheGivenAlignmentOnly) {
  const PointCloud source = test::AsymmetricShape(5000, 21);
  const Eigen::Matrix4d gt = test::MakeTransform(0.9, {0, 0, 1}, {0.3, -0.1, 0.05});
  const PointCloud target = test::WithNoise(test::Transformed(test::AsymmetricShape(5000, 22), gt), 0.0005, 23);
  RegistrationOptions o = TestOptions();
  o.features.normal_radius_m = 0.012;
  o.features.feature_radius_m = 0.02;
  FeatureCache cache;
  const auto registered = RegisterClouds(source, target, o, &cache);
  ASSERT_TRUE(registered.ok()) << registered.status().ToString();
  ASSERT_LT(test::RotationErrorDeg(registered->target_T_source, gt), 1.0);

  // Near the truth, and half a turn about the vertical through the target's centroid.
  const Eigen::Matrix4d near = test::MakeTransform(0.05, {1, 1, 0}, {0.004, 0, -0.003}) * gt;
  const Eigen::Vector3d c = Centroid(target);
  const Eigen::Matrix4d turn = test::MakeTransform(M_PI, {0, 0, 1}, c - Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()) * c);
  const auto uncached = RefineRegistration(source, target, o, {near});
  const auto cached = RefineRegistration(source, target, o, {near, turn * gt}, &cache);
  ASSERT_TRUE(uncached.ok() && cached.ok()) << uncached.status().ToString();
  ASSERT_EQ(uncached->size(), 1u);
  ASSERT_EQ(cached->size(), 2u);
  const auto& from_near = (*cached)[0];
  ASSERT_TRUE((*uncached)[0].ok() && from_near.ok()) << from_near.status().ToString();
  EXPECT_TRUE(from_near->source_features_cached && from_near->target_features_cached);
  EXPECT_EQ(from_near->target_T_source, (*uncached)[0]->target_T_source);
  EXPECT_EQ(from_near->coarse_target_T_source, near);
  EXPECT_EQ(from_near->attempts, 1);
  EXPECT_TRUE(from_near->refined);
  EXPECT_LT(test::RotationErrorDeg(from_near->target_T_source, registered->target_T_source), 0.2);
  EXPECT_LT(test::TranslationError(from_near->target_T_source, registered->target_T_source), 5e-4);
  EXPECT_NEAR(from_near->fitness, registered->fitness, 0.02);

  // From half a turn a local refinement does not find its way back, and the worse fit says so.
  const auto& from_turn = (*cached)[1];
  ASSERT_TRUE(from_turn.ok()) << from_turn.status().ToString();
  EXPECT_EQ(from_turn->coarse_target_T_source, turn * gt);
  EXPECT_GT(test::RotationErrorDeg(from_turn->target_T_source, gt), 90.0);
  EXPECT_LT(from_turn->fitness, registered->fitness);
}

// A refinement from a known start needs no descriptors: it lands where the full one does,
// and a cache entry made without them never serves a registration, which matches them.
TEST(RegistrationTest, RefineRegistrationWithoutDescriptorsAndTheCacheKeepsThemApart) {
  const PointCloud source = test::AsymmetricShape(5000, 31);
  const Eigen::Matrix4d gt = test::MakeTransform(0.7, {0, 0, 1}, {0.2, 0.1, -0.05});
  const PointCloud target = test::WithNoise(test::Transformed(test::AsymmetricShape(5000, 32), gt), 0.0005, 33);
  RegistrationOptions o = TestOptions();
  o.features.normal_radius_m = 0.012;
  o.features.feature_radius_m = 0.02;
  RegistrationOptions surface = o;
  surface.features.descriptors = false;
  const Eigen::Matrix4d near = test::MakeTransform(0.05, {1, 1, 0}, {0.004, 0, -0.003}) * gt;
  FeatureCache cache;
  const auto full = RefineRegistration(source, target, o, {near});
  const auto local = RefineRegistration(source, target, surface, {near}, &cache);
  ASSERT_TRUE(full.ok() && local.ok()) << local.status().ToString();
  ASSERT_TRUE((*full)[0].ok() && (*local)[0].ok()) << (*local)[0].status().ToString();
  EXPECT_LT(test::RotationErrorDeg((*local)[0]->target_T_source, (*full)[0]->target_T_source), 0.05);
  EXPECT_LT(test::TranslationError((*local)[0]->target_T_source, (*full)[0]->target_T_source), 1e-4);
  EXPECT_NEAR((*local)[0]->fitness, (*full)[0]->fitness, 0.01);
  EXPECT_EQ(cache.Stats().entries, 2u);

  const auto registered = RegisterClouds(source, target, o, &cache);
  ASSERT_TRUE(registered.ok()) << registered.status().ToString();
  EXPECT_FALSE(registered->source_features_cached || registered->target_features_cached);
  EXPECT_LT(test::RotationErrorDeg(registered->target_T_source, gt), 1.0);

  const auto refused = RegisterClouds(source, target, surface);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("features.descriptors"), std::string::npos) << refused.status().message();
}

// With threads to spare the starts are refined side by side: every result is the one a
// single thread gives, in the starts' order, a failing start's error included.
TEST(RegistrationTest, RefineRegistrationGivesEachStartTheSameAnswerOnAnyThreadCount) {
  const PointCloud source = test::AsymmetricShape(3000, 41);
  const Eigen::Matrix4d gt = test::MakeTransform(0.4, {0, 0, 1}, {0.1, 0.2, 0.0});
  const PointCloud target = test::WithNoise(test::Transformed(test::AsymmetricShape(3000, 42), gt), 0.0005, 43);
  RegistrationOptions o = TestOptions();
  o.features.normal_radius_m = 0.012;
  o.features.feature_radius_m = 0.02;
  o.features.descriptors = false;
  o.refinement.max_points = 256;
  std::vector<Eigen::Matrix4d> starts;
  for (int k = 0; k < 7; ++k) starts.push_back(test::MakeTransform(0.3 * k, {0, 0, 1}, {0.002 * k, 0, 0}) * gt);
  starts.push_back(test::MakeTransform(0.0, {0, 0, 1}, {5.0, 5.0, 5.0}) * gt);  // far from everything: an error
  std::vector<StatusOr<std::vector<StatusOr<RegistrationResult>>>> runs;
  for (int threads : {1, 2, 3}) {
    o.features.threads = threads;
    runs.push_back(RefineRegistration(source, target, o, starts));
    ASSERT_TRUE(runs.back().ok()) << runs.back().status().ToString();
    ASSERT_EQ(runs.back()->size(), starts.size());
  }
  ASSERT_FALSE((*runs[0]).back().ok());
  for (std::size_t r = 1; r < runs.size(); ++r) {
    for (std::size_t k = 0; k < starts.size(); ++k) {
      const auto& one = (*runs[0])[k];
      const auto& other = (*runs[r])[k];
      ASSERT_EQ(one.ok(), other.ok()) << "start " << k;
      if (!one.ok()) {
        EXPECT_EQ(one.status().message(), other.status().message());
        continue;
      }
      EXPECT_EQ(other->target_T_source, one->target_T_source) << "start " << k;
      EXPECT_EQ(other->fitness, one->fitness) << "start " << k;
      EXPECT_EQ(other->coarse_target_T_source, starts[k]);
    }
  }
}

TEST(RegistrationTest, RefineRegistrationRejectsBadInputLikeRegisterClouds) {
  RegistrationOptions o = TestOptions();
  const auto empty = RefineRegistration(PointCloud{}, test::AsymmetricShape(500, 1), o, {Eigen::Matrix4d::Identity()});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(empty.status().message().find("source"), std::string::npos) << empty.status().message();
}

TEST(RegistrationTest, FeatureCacheIsBounded) {
  FeatureCacheOptions options;
  options.max_entries = 2;
  FeatureCache cache(options);
  for (std::uint64_t key = 1; key <= 5; ++key) {
    auto f = std::make_shared<CloudFeatures>();
    f->cloud = test::AsymmetricShape(10, key);
    cache.Insert(key, f);
  }
  const auto stats = cache.Stats();
  EXPECT_EQ(stats.entries, 2u);
  EXPECT_EQ(stats.evictions, 3u);
  EXPECT_EQ(cache.Find(1), nullptr);
  EXPECT_NE(cache.Find(5), nullptr);
}

struct DegenerateCase {
  const char* name;
  PointCloud source;
  StatusCode code;
  const char* message_part;
};

// A tuple test that keeps almost nothing (its distance ratio must be 0.9999): without the
// rescue that is "too few correspondences"; with it the compatible matches still give the
// transform, and the result says FGR's answer was not among the attempts.
TEST(RegistrationTest, CompatibleMatchesRescueAFailedTupleTest) {
  const Eigen::Matrix4d gt = test::MakeTransform(-1.4, {0.3, 1, -0.2}, {-0.2, 0.6, 0.1});
  const PointCloud source = test::WithNoise(Cut(test::AsymmetricShape(8000, 2), {1, 0.3, 0}, 0.06f), 1e-3, 3);
  const PointCloud target =
      test::Transformed(test::WithNoise(Cut(test::AsymmetricShape(8000, 4), {-1, 0.2, 0}, 0.06f), 1e-3, 5), gt);
  RegistrationOptions starved = TestOptions();
  starved.fgr.tuple_scale = 0.9999;
  starved.retry_when_fgr_fails = false;
  const auto failed = RegisterClouds(source, target, starved);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(failed.status().message().find("too few correspondences"), std::string::npos) << failed.status().message();

  starved.retry_when_fgr_fails = true;
  const auto rescued = RegisterClouds(source, target, starved);
  ASSERT_TRUE(rescued.ok()) << rescued.status().ToString();
  EXPECT_LT(rescued->fgr.correspondences, static_cast<std::size_t>(starved.fgr.min_correspondences));
  EXPECT_GT(rescued->fgr.mutual_matches, 0u);
  EXPECT_GE(rescued->answer_attempt, 1);
  EXPECT_LE(rescued->attempts, starved.max_attempts);
  EXPECT_EQ(rescued->fgr_refined_fitness, 0.0);  // there was no FGR answer to refine
  EXPECT_TRUE(rescued->refined);
  EXPECT_LT(test::RotationErrorDeg(rescued->target_T_source, gt), 1.0);
  EXPECT_GT(rescued->fitness, 0.5);

  // Without retries there is nothing to rescue with.
  starved.max_attempts = 1;
  const auto single = RegisterClouds(source, target, starved);
  ASSERT_FALSE(single.ok());
  EXPECT_NE(single.status().message().find("too few correspondences"), std::string::npos);
}

TEST(RegistrationTest, DegenerateInputIsAnErrorWithAReason) {
  const PointCloud good = test::AsymmetricShape(2000, 12);
  PointCloud equal;
  equal.points.assign(500, Eigen::Vector3f(0.1f, 0.2f, 0.3f));
  PointCloud line;
  for (int i = 0; i < 500; ++i) line.points.emplace_back(0.001f * static_cast<float>(i), 0.f, 0.f);
  PointCloud nan = good;
  nan.points[10].y() = std::numeric_limits<float>::quiet_NaN();
  PointCloud few;
  few.points.assign(good.points.begin(), good.points.begin() + 5);
  const DegenerateCase cases[] = {
      {"empty", PointCloud{}, StatusCode::kInvalidArgument, "source: 0 points"},
      {"few", few, StatusCode::kInvalidArgument, "need at least 10"},
      {"equal", equal, StatusCode::kFailedPrecondition, "coincide"},
      {"line", line, StatusCode::kFailedPrecondition, "line"},
      {"nan", nan, StatusCode::kInvalidArgument, "non-finite"},
  };
  for (const auto& c : cases) {
    const auto r = RegisterClouds(c.source, good, TestOptions());
    ASSERT_FALSE(r.ok()) << c.name;
    EXPECT_EQ(r.status().code(), c.code) << c.name << ": " << r.status().ToString();
    EXPECT_NE(r.status().message().find(c.message_part), std::string::npos) << c.name << ": " << r.status().message();
  }
  // Too few correspondences: two unrelated random blobs.
  std::mt19937_64 rng(13);
  PointCloud blob;
  for (int i = 0; i < 300; ++i) blob.points.emplace_back(UniformUnit(rng), UniformUnit(rng), UniformUnit(rng));
  RegistrationOptions strict = TestOptions();
  strict.fgr.min_correspondences = 100000;
  strict.retry_when_fgr_fails = false;
  const auto r = RegisterClouds(blob, good, strict);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("too few correspondences"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace adpro
