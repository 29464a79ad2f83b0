#include "adpro/pipeline/probe_start.h"

#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "adpro/geometry/vertical_turn.h"
#include "adpro/pipeline/inc_registration.h"
#include "adpro/pipeline/policy.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/task/place_twin.h"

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

// A probe placed a quarter turn off about the vertical (the refinement's basin does not
// reach that far) is found again by the turned starts: validation episode `index`, one
// twin, the truth turned about the vertical through the held object as placed there.
TEST(ProbeStartTest, TheTurnedStartsFindAProbeAQuarterTurnOff) {
  task::PlaceTwinOptions task_options;
  task_options.copies = 1;
  const std::uint64_t index = 0;
  auto episode = task::GeneratePlaceTwin(task_options, 1'000'000 + index);
  ASSERT_TRUE(episode.ok());
  const PointCloud held = HeldObjectPoints(episode->gripper, episode->world_T_gripper_current,
                                           episode->gripper_width_current_m, PolicyOptions{}.inc_self_filter);
  const Pose& truth = episode->world_T_gripper_target;
  const PointCloud placed = TransformedCloud(held, (truth * episode->world_T_gripper_current.Inverse()).Matrix());
  const Pose probe = Pose::FromMatrix(TurnAboutVertical(Centroid(placed), M_PI / 2)) * truth;
  const RegistrationOptions registration = PolicyOptions{}.registration;
  ProbeStartOptions options;
  options.turns = 3;  // a quarter turn apart: the probe's own placement and three more

  const auto placement = [&](const RegistrationResult& r) {
    return task::EvaluatePlacement(*episode,
                                   Pose::FromMatrix(r.target_T_source) * episode->world_T_gripper_current);
  };
  const StatusOr<RegistrationResult> alone =
      RefineFromProbe(held, ProbePlacementCrop(held, episode->scene, probe, episode->world_T_gripper_current, options),
                      probe, episode->world_T_gripper_current, registration, options);
  ASSERT_TRUE(alone.ok()) << alone.status().ToString();
  EXPECT_FALSE(placement(*alone).success) << "the refinement alone should stay a quarter turn off";
  const StatusOr<ProbeTurnsResult> turns =
      RefineFromProbeTurns(held, episode->scene, probe, episode->world_T_gripper_current, registration, options);
  ASSERT_TRUE(turns.ok()) << turns.status().ToString();
  const RegistrationResult& turned = turns->refined;
  const task::PlacementResult found = placement(turned);
  EXPECT_TRUE(found.success) << found.position_error_m << " m, " << found.rotation_error_rad << " rad";
  // The probe is the truth turned a quarter turn counter-clockwise: turning it back is
  // three quarters more, the third of the four starts.
  EXPECT_EQ(turns->turn, 3);
  EXPECT_EQ(turned.attempts, 4);
  EXPECT_EQ(turned.answer_attempt, 4);
  EXPECT_GE(turned.fitness, options.turn_min_fitness);
  EXPECT_GT(turned.time_ms.total, turned.time_ms.refine);

  // With all points kept, the target is still the crop around the starts, not the scene.
  options.points = 0;
  const StatusOr<ProbeTurnsResult> all_points =
      RefineFromProbeTurns(held, episode->scene, probe, episode->world_T_gripper_current, registration, options);
  ASSERT_TRUE(all_points.ok()) << all_points.status().ToString();
  EXPECT_LT(all_points->refined.target_points, episode->scene.size());
  EXPECT_GT(all_points->refined.target_points, ProbeStartOptions{}.points);

  // Another draw of the probe, placed at the truth, wins over the probe and its half turn
  // (neither reaches a quarter turn) and is named by its index; without turns it is still
  // screened against the probe's placement.
  options.points = ProbeStartOptions{}.points;
  options.turns = 1;
  const StatusOr<ProbeTurnsResult> drawn = RefineFromProbeTurns(
      held, episode->scene, probe, episode->world_T_gripper_current, registration, options, {probe, truth});
  ASSERT_TRUE(drawn.ok()) << drawn.status().ToString();
  EXPECT_EQ(drawn->draw, 2);
  EXPECT_EQ(drawn->turn, 0);
  EXPECT_EQ(drawn->refined.attempts, options.turns + 1 + 2);
  EXPECT_EQ(drawn->refined.answer_attempt, options.turns + 1 + 2);
  EXPECT_TRUE(placement(drawn->refined).success);

  options.turns = 0;
  const StatusOr<ProbeTurnsResult> no_turns = RefineFromProbeTurns(
      held, episode->scene, probe, episode->world_T_gripper_current, registration, options, {truth});
  ASSERT_TRUE(no_turns.ok()) << no_turns.status().ToString();
  EXPECT_EQ(no_turns->draw, 1);
  EXPECT_EQ(no_turns->refined.attempts, 2);
  EXPECT_TRUE(placement(no_turns->refined).success);
  EXPECT_EQ(RefineFromProbeTurns(held, episode->scene, probe, episode->world_T_gripper_current, registration, options)
                .status()
                .code(),
            StatusCode::kInvalidArgument);
}

// The local answer scored on the search's crop: from the truth it stays there and fits,
// with every point of the crop and no descriptors; a crop too small for the refinement is
// refused, naming the counts.
TEST(ProbeStartTest, TheRefinementOnTheSearchCropKeepsEveryPointOfIt) {
  task::PlaceTwinOptions task_options;
  task_options.copies = 2;
  auto episode = task::GeneratePlaceTwin(task_options, 1'000'000 + 4);
  ASSERT_TRUE(episode.ok());
  const PointCloud held = HeldObjectPoints(episode->gripper, episode->world_T_gripper_current,
                                           episode->gripper_width_current_m, PolicyOptions{}.inc_self_filter);
  const Pose& truth = episode->world_T_gripper_target;
  const Eigen::Matrix4d start = (truth * episode->world_T_gripper_current.Inverse()).Matrix();
  const PointCloud crop = SceneNear(episode->scene, truth.position, ProbeStartOptions{}.search_radius_m);
  ASSERT_LT(crop.size(), episode->scene.size());
  const RegistrationOptions registration = PolicyOptions{}.registration;
  const StatusOr<RegistrationResult> refined = RefineOnSearchCrop(held, crop, start, registration);
  ASSERT_TRUE(refined.ok()) << refined.status().ToString();
  EXPECT_EQ(refined->target_points, crop.size());
  EXPECT_EQ(refined->fgr.mutual_matches, 0u);
  EXPECT_GE(refined->fitness, ProbeStartOptions{}.search_crop_refine_min_fitness);
  const task::PlacementResult placed =
      task::EvaluatePlacement(*episode, Pose::FromMatrix(refined->target_T_source) * episode->world_T_gripper_current);
  EXPECT_TRUE(placed.success) << placed.position_error_m << " m, " << placed.rotation_error_rad << " rad";

  PointCloud tiny;
  tiny.points.assign(crop.points.begin(), crop.points.begin() + (kProbeCropMinPoints - 1));
  const StatusOr<RegistrationResult> refused = RefineOnSearchCrop(held, tiny, start, registration);
  EXPECT_EQ(refused.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find(std::to_string(kProbeCropMinPoints)), std::string::npos);
}

// The confirmation of a placement that fits: a placement half a turn off (the refinement from
// there stays there) is replaced by its half turn, with the crop's features from the first
// refinement's cache; a placement at the truth is kept against a worse alternative, and a
// right draw replaces a wrong placement. Validation episode 0, one twin.
TEST(ProbeStartTest, TheConfirmationReplacesAPlacementOnlyWithOneThatFitsBetter) {
  task::PlaceTwinOptions task_options;
  task_options.copies = 1;
  auto episode = task::GeneratePlaceTwin(task_options, 1'000'000);
  ASSERT_TRUE(episode.ok());
  const PointCloud held = HeldObjectPoints(episode->gripper, episode->world_T_gripper_current,
                                           episode->gripper_width_current_m, PolicyOptions{}.inc_self_filter);
  const Pose& truth = episode->world_T_gripper_target;
  const Pose& current = episode->world_T_gripper_current;
  const PointCloud placed_at_truth = TransformedCloud(held, (truth * current.Inverse()).Matrix());
  const Pose half_turned = Pose::FromMatrix(TurnAboutVertical(Centroid(placed_at_truth), M_PI)) * truth;
  const RegistrationOptions registration = PolicyOptions{}.registration;
  const ProbeStartOptions options;
  const auto placement = [&](const RegistrationResult& r) {
    return task::EvaluatePlacement(*episode, Pose::FromMatrix(r.target_T_source) * current);
  };

  FeatureCache cache(FeatureCacheOptions{/*max_entries=*/2});
  const PointCloud wrong_crop = ProbePlacementCrop(held, episode->scene, half_turned, current, options);
  const StatusOr<RegistrationResult> wrong =
      RefineFromProbe(held, wrong_crop, half_turned, current, registration, options, &cache);
  ASSERT_TRUE(wrong.ok()) << wrong.status().ToString();
  ASSERT_FALSE(placement(*wrong).success) << "the refinement from half a turn off should stay there";
  const FeatureCacheStats before = cache.Stats();
  const StatusOr<ProbeTurnsResult> turned =
      ConfirmProbePlacement(held, wrong_crop, *wrong, current, registration, options, {}, &cache);
  ASSERT_TRUE(turned.ok()) << turned.status().ToString();
  EXPECT_EQ(turned->turn, 1);
  EXPECT_EQ(turned->draw, 0);
  EXPECT_GT(turned->refined.fitness, wrong->fitness);
  const task::PlacementResult found = placement(turned->refined);
  EXPECT_TRUE(found.success) << found.position_error_m << " m, " << found.rotation_error_rad << " rad";
  EXPECT_EQ(cache.Stats().misses, before.misses) << "the crop and the held object are the first refinement's";
  EXPECT_GT(cache.Stats().hits, before.hits);

  // From the truth: its half turn fits worse, and the placement is kept as it was.
  const PointCloud right_crop = ProbePlacementCrop(held, episode->scene, truth, current, options);
  const StatusOr<RegistrationResult> right =
      RefineFromProbe(held, right_crop, truth, current, registration, options, &cache);
  ASSERT_TRUE(right.ok()) << right.status().ToString();
  ASSERT_TRUE(placement(*right).success);
  const StatusOr<ProbeTurnsResult> kept =
      ConfirmProbePlacement(held, right_crop, *right, current, registration, options, {half_turned}, &cache);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->turn, 0);
  EXPECT_EQ(kept->draw, 0);
  EXPECT_TRUE(kept->refined.target_T_source.isApprox(right->target_T_source));
  EXPECT_EQ(kept->refined.fitness, right->fitness);

  // Another draw at the truth replaces the wrong placement and is named by its place.
  const StatusOr<ProbeTurnsResult> drawn =
      ConfirmProbePlacement(held, wrong_crop, *wrong, current, registration, options, {half_turned, truth}, &cache);
  ASSERT_TRUE(drawn.ok()) << drawn.status().ToString();
  EXPECT_EQ(drawn->draw, 2);
  EXPECT_EQ(drawn->turn, 0);
  EXPECT_TRUE(placement(drawn->refined).success);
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
  o.confirm_below_fitness = 1.1;
  EXPECT_NE(o.Validate().message().find("probe_start.confirm_below_fitness must be in [0, 1]"), std::string::npos);
  o.confirm_below_fitness = 0.0;
  EXPECT_TRUE(o.Validate().ok()) << "0 is off";
  o = ProbeStartOptions{};
  o.search_radius_m = -0.1;
  EXPECT_NE(o.Validate().message().find("probe_start.search_radius_m"), std::string::npos);
  o = ProbeStartOptions{};
  o.search_min_fitness = 2.0;
  EXPECT_NE(o.Validate().message().find("probe_start.search_min_fitness"), std::string::npos);
  o = ProbeStartOptions{};
  o.search_crop_refine_min_fitness = -0.1;
  EXPECT_NE(o.Validate().message().find("probe_start.search_crop_refine_min_fitness must be in [0, 1]"),
            std::string::npos);
  o.search_crop_refine_min_fitness = 0.0;
  EXPECT_TRUE(o.Validate().ok()) << "0 is off";
  o = ProbeStartOptions{};
  o.draws = 0;
  EXPECT_NE(o.Validate().message().find("probe_start.draws must be in [1, 16]"), std::string::npos);
  o.draws = 17;
  EXPECT_NE(o.Validate().message().find("probe_start.draws"), std::string::npos);
  o.draws = 1;
  EXPECT_TRUE(o.Validate().ok()) << "1 is the probe alone";
  o = ProbeStartOptions{};
  o.turns = -1;
  EXPECT_NE(o.Validate().message().find("probe_start.turns"), std::string::npos);
  o = ProbeStartOptions{};
  o.turns = 36;
  EXPECT_NE(o.Validate().message().find("probe_start.turns must be in [0, 35]"), std::string::npos);
  o.turns = 0;
  EXPECT_TRUE(o.Validate().ok()) << "0 turns is off, not an error";
  o = ProbeStartOptions{};
  o.turn_min_fitness = 1.5;
  EXPECT_NE(o.Validate().message().find("probe_start.turn_min_fitness"), std::string::npos);
  o = ProbeStartOptions{};
  o.turn_screen_points = 15;
  EXPECT_NE(o.Validate().message().find("probe_start.turn_screen_points must be >= 16"), std::string::npos);
  o = ProbeStartOptions{};
  o.turn_screen_iterations = 0;
  EXPECT_NE(o.Validate().message().find("probe_start.turn_screen_iterations must be in [1, 100]"), std::string::npos);
  o.turn_screen_iterations = 101;
  EXPECT_NE(o.Validate().message().find("probe_start.turn_screen_iterations"), std::string::npos);
}

}  // namespace
}  // namespace adpro
