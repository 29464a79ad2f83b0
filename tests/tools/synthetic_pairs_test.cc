// Benchmark B1's acceptance on a small, seeded sample: synthetic pairs made from the real
// scans register successfully. The scene scans live in ../shared/data/real (2.5 MB each,
// not committed); without them the scene test is skipped and says so.
#include "pairs/synthetic_pairs.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "adpro/cloud/pcd_io.h"
#include "adpro/registration/registration.h"

namespace adpro::tools {
namespace {

TEST(SyntheticPairsTest, GroundTruthIsExactAndErrorsMeasureIt) {
  const auto milk = ReadPcd(std::string(ADPRO_TEST_DATA_DIR) + "/milk.pcd");
  ASSERT_TRUE(milk.ok());
  const auto pair = MakeObjectPair(milk->cloud, 5, PairOptions{});
  ASSERT_TRUE(pair.ok());
  EXPECT_EQ(pair->source.size(), 4096u);
  EXPECT_EQ(pair->target.size(), 4096u);
  const PairError at_truth = EvaluatePair(*pair, pair->target_T_source);
  EXPECT_LT(at_truth.rotation_deg, 1e-6);
  EXPECT_LT(at_truth.translation_fraction, 1e-9);
  EXPECT_LT(at_truth.symmetric_fraction, 1e-9);
  const PairError at_identity = EvaluatePair(*pair, Eigen::Matrix4d::Identity());
  EXPECT_GT(at_identity.rotation_deg + 100 * at_identity.translation_fraction, 1.0);
  // Same seed, same pair.
  const auto again = MakeObjectPair(milk->cloud, 5, PairOptions{});
  EXPECT_EQ(again->target_T_source, pair->target_T_source);
}

TEST(SyntheticPairsTest, SceneCropPairsRegister) {
  const std::string scene_file = std::string(ADPRO_SHARED_DATA_DIR) + "/table_scene_mug_stereo_textured.pcd";
  if (!std::filesystem::exists(scene_file)) GTEST_SKIP() << "no " << scene_file;
  PcdReadOptions read;
  read.non_finite = NonFinitePolicy::kDrop;
  const auto scene = ReadPcd(scene_file, read);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  RegistrationOptions options;
  options.num_points = 0;
  int success = 0;
  const int pairs = 8;
  for (int i = 0; i < pairs; ++i) {
    const auto pair = MakeSceneCropPair(scene->cloud, 100 + static_cast<std::uint64_t>(i), PairOptions{});
    ASSERT_TRUE(pair.ok()) << pair.status().ToString();
    const auto r = RegisterClouds(pair->source, pair->target, options);
    if (!r.ok()) continue;
    const PairError e = EvaluatePair(*pair, r->target_T_source);
    success += e.rotation_deg < 5.0 && e.translation_fraction < 0.02;
  }
  // B1 measures ~90% on this kind of pair (docs/registration.md); a regression shows here.
  EXPECT_GE(success, 6) << success << " of " << pairs;
}

TEST(SyntheticPairsTest, AFlippedFgrAnswerIsReplacedByACompatibleHypothesis) {
  // B1's pair milk_49 (100 pairs per base): FGR's largest consistent group is a ~180 deg
  // flip whose refined fitness is below the retry threshold; a compatible-match hypothesis
  // refines to the truth with a higher fitness.
  const auto milk = ReadPcd(std::string(ADPRO_TEST_DATA_DIR) + "/milk.pcd");
  ASSERT_TRUE(milk.ok());
  const PairBase& base = B1Bases()[0];
  ASSERT_STREQ(base.name, "milk");
  const auto pair = MakePair(milk->cloud, base, PairSeed(1, 0, 100, 49), PairOptions{});
  ASSERT_TRUE(pair.ok()) << pair.status().ToString();
  RegistrationOptions fgr_only;
  fgr_only.num_points = 0;
  fgr_only.max_attempts = 1;
  const auto flipped = RegisterClouds(pair->source, pair->target, fgr_only);
  ASSERT_TRUE(flipped.ok()) << flipped.status().ToString();
  EXPECT_GT(EvaluatePair(*pair, flipped->target_T_source).rotation_deg, 90.0);
  EXPECT_LT(flipped->fitness, fgr_only.retry_below_fitness);
  EXPECT_EQ(flipped->attempts, 1);

  RegistrationOptions options;
  options.num_points = 0;
  const auto r = RegisterClouds(pair->source, pair->target, options);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const PairError e = EvaluatePair(*pair, r->target_T_source);
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_LT(e.translation_fraction, 0.005);
  EXPECT_GT(r->answer_attempt, 1);
  EXPECT_LE(r->attempts, options.max_attempts);
  EXPECT_GT(r->fitness, flipped->fitness + 0.1);
  EXPECT_GT(EvaluatePair(*pair, r->fgr.target_T_source).rotation_deg, 90.0);  // FGR's own answer is kept as it was
}

}  // namespace
}  // namespace adpro::tools
