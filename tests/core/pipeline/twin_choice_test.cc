#include "adpro/pipeline/twin_choice.h"

#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "adpro/pipeline/inc_registration.h"
#include "adpro/pipeline/policy.h"
#include "adpro/task/place_twin.h"

namespace adpro {
namespace {

class TwinChoiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = NoisePredictor::Load(ADPRO_DEFAULT_MODEL_DIR);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    model_ = *model;
    auto schedule = ScheduleForModel(model_->config());
    ASSERT_TRUE(schedule.ok());
    schedule_ = std::make_unique<NoiseSchedule>(*schedule);
  }

  struct Outcome {
    StatusOr<RegistrationResult> result = Internal("not run");
    TwinChoiceReport report;
    task::PlacementResult placement;
  };

  // Validation episode `index` with `copies` twins, registered as adpro-eval does it.
  Outcome Register(int copies, std::uint64_t index, const PolicyOptions& options_in, FeatureCache* cache = nullptr) {
    task::PlaceTwinOptions task_options;
    task_options.copies = copies;
    auto episode = task::GeneratePlaceTwin(task_options, 1'000'000 + index);
    EXPECT_TRUE(episode.ok());
    const PolicyInput input{episode->gripper, episode->scene, episode->instruction,
                            episode->world_T_gripper_current, episode->gripper_width_current_m};
    PolicyOptions options = options_in;
    options.seed = episode->seed + 1;
    const NetworkClouds clouds = SubsampleForNetwork(input, model_->config(), options.seed);
    Outcome out;
    out.result = RegisterAndChooseTwin(input, options, *model_, *schedule_, clouds.scene, clouds.gripper, cache,
                                       &out.report);
    if (out.result.ok()) {
      out.placement = task::EvaluatePlacement(
          *episode, Pose::FromMatrix(out.result->target_T_source) * input.world_T_gripper_current);
    }
    return out;
  }

  std::shared_ptr<const NoisePredictor> model_;
  std::unique_ptr<NoiseSchedule> schedule_;
};

// A placement's errors, for a failure's message.
std::string HowFarOff(const task::PlacementResult& placement) {
  return std::to_string(placement.position_error_m) + " m, " + std::to_string(placement.rotation_error_rad) + " rad";
}

// The twin and turn choice as they run with the probe start off (the turn check with it).
PolicyOptions WithoutProbeStart() {
  PolicyOptions o;
  o.inc_probe_start.enabled = false;
  o.twin_choice.turns = true;
  return o;
}

// Validation episode 3 with two twins: the registration alone lands on the other twin; the
// probe, which reads the instruction, disagrees, and the second search finds the right one.
TEST_F(TwinChoiceTest, TheProbeMovesTheRegistrationToTheInstructedTwin) {
  PolicyOptions off = WithoutProbeStart();
  off.twin_choice.enabled = false;
  const Outcome alone = Register(2, 3, off);
  ASSERT_TRUE(alone.result.ok()) << alone.result.status().ToString();
  EXPECT_FALSE(alone.report.probed);
  EXPECT_GT(alone.placement.position_error_m, 0.04) << "expected the other twin";

  const Outcome chosen = Register(2, 3, WithoutProbeStart());
  ASSERT_TRUE(chosen.result.ok()) << chosen.result.status().ToString();
  EXPECT_TRUE(chosen.report.probed && chosen.report.searched && chosen.report.switched);
  EXPECT_GT(chosen.report.probe_distance_m, PolicyOptions{}.twin_choice.disagreement_m);
  EXPECT_TRUE(chosen.report.context.valid());
  EXPECT_TRUE(chosen.placement.success) << HowFarOff(chosen.placement);

  // A second answer that must fit far better than the first is never taken.
  PolicyOptions strict = WithoutProbeStart();
  strict.twin_choice.min_relative_fitness = 2.0;
  const Outcome kept = Register(2, 3, strict);
  ASSERT_TRUE(kept.result.ok());
  EXPECT_TRUE(kept.report.searched);
  EXPECT_FALSE(kept.report.switched);
  EXPECT_EQ(kept.result->target_T_source, alone.result->target_T_source);
}

// One twin: whatever the probe says, the answer is the registration's own.
TEST_F(TwinChoiceTest, WithOneTwinTheRegistrationStands) {
  PolicyOptions off = WithoutProbeStart();
  off.twin_choice.enabled = false;
  const Outcome alone = Register(1, 0, off);
  const Outcome chosen = Register(1, 0, WithoutProbeStart());
  ASSERT_TRUE(alone.result.ok() && chosen.result.ok());
  EXPECT_TRUE(chosen.report.probed);
  EXPECT_FALSE(chosen.report.switched);
  EXPECT_EQ(chosen.result->target_T_source, alone.result->target_T_source);
  EXPECT_TRUE(chosen.placement.success);
}

// Validation episode 2 with one twin: the registration alone places the held object half a
// turn from the truth (the block fits about as well either way); the probe's rotation
// disagrees, and the answer refined from the turned start is taken.
TEST_F(TwinChoiceTest, TheProbeTurnsAHalfTurnedRegistration) {
  PolicyOptions off = WithoutProbeStart();
  off.twin_choice.turns = false;
  const Outcome alone = Register(1, 2, off);
  ASSERT_TRUE(alone.result.ok()) << alone.result.status().ToString();
  EXPECT_FALSE(alone.report.turn_checked);
  EXPECT_GT(alone.placement.rotation_error_rad, 150.0 * M_PI / 180.0) << "expected the half-turned answer";

  // With the cache the turned answers are refined from the features the registration left
  // there, and the answer is the one computed without it.
  FeatureCache cache;
  const Outcome chosen = Register(1, 2, WithoutProbeStart(), &cache);
  ASSERT_TRUE(chosen.result.ok()) << chosen.result.status().ToString();
  EXPECT_TRUE(chosen.report.turn_checked && chosen.report.turned);
  EXPECT_TRUE(chosen.result->source_features_cached && chosen.result->target_features_cached);
  const Outcome uncached = Register(1, 2, WithoutProbeStart());
  ASSERT_TRUE(uncached.result.ok());
  EXPECT_FALSE(uncached.result->target_features_cached);
  EXPECT_EQ(uncached.result->target_T_source, chosen.result->target_T_source);
  EXPECT_EQ(chosen.report.outcome(), TwinChoiceOutcome::kTurned);
  EXPECT_GT(chosen.report.probe_rotation_deg, PolicyOptions{}.twin_choice.turn_disagreement_deg);
  EXPECT_TRUE(chosen.placement.success) << HowFarOff(chosen.placement);
  EXPECT_GE(chosen.result->fitness, PolicyOptions{}.twin_choice.turn_min_relative_fitness * alone.result->fitness);

  // A turned answer that must fit far better than the answer is never taken.
  PolicyOptions strict = WithoutProbeStart();
  strict.twin_choice.turn_min_relative_fitness = 2.0;
  const Outcome kept = Register(1, 2, strict);
  ASSERT_TRUE(kept.result.ok());
  EXPECT_TRUE(kept.report.turn_checked);
  EXPECT_FALSE(kept.report.turned);
  EXPECT_EQ(kept.report.outcome(), TwinChoiceOutcome::kKept);
  EXPECT_EQ(kept.result->target_T_source, alone.result->target_T_source);
}

// The probe start: the probe's placement refined on the scene around it is the answer when
// it fits well, with no global registration. When it must fit better than it does, the
// registration searches near the probe first; without that search the answer is exactly
// the one without the probe start.
TEST_F(TwinChoiceTest, TheProbeStartSkipsTheRegistrationWhenItFits) {
  PolicyOptions on;
  on.inc_probe_start.enabled = true;
  const Outcome local = Register(2, 1, on);
  ASSERT_TRUE(local.result.ok()) << local.result.status().ToString();
  EXPECT_TRUE(local.report.probed && local.report.probe_refined);
  EXPECT_EQ(local.report.outcome(), TwinChoiceOutcome::kProbeRefined);
  EXPECT_FALSE(local.report.searched || local.report.turn_checked);
  EXPECT_TRUE(local.report.context.valid());
  EXPECT_LE(local.result->target_points, on.inc_probe_start.points);
  EXPECT_GE(local.result->fitness, on.inc_probe_start.min_fitness);
  ASSERT_LT(local.result->fitness, 1.0);
  EXPECT_TRUE(local.placement.success) << HowFarOff(local.placement);

  PolicyOptions off;
  off.inc_probe_start.enabled = false;
  const Outcome global = Register(2, 1, off);
  ASSERT_TRUE(global.result.ok()) << global.result.status().ToString();
  PolicyOptions unreachable = on;
  unreachable.inc_probe_start.min_fitness = 1.0;
  unreachable.inc_probe_start.turn_min_fitness = 1.0;
  unreachable.inc_probe_start.search_crop_refine_min_fitness = 0.0;
  const Outcome near = Register(2, 1, unreachable);
  ASSERT_TRUE(near.result.ok()) << near.result.status().ToString();
  EXPECT_TRUE(near.report.searched_near_probe && near.report.near_probe_kept && !near.report.probe_refined);
  EXPECT_GT(near.result->fgr.mutual_matches, 0u) << "a registration ran";
  EXPECT_LT(near.result->target_points, global.result->target_points) << "on the scene near the probe";
  EXPECT_TRUE(near.placement.success) << HowFarOff(near.placement);
  unreachable.inc_probe_start.search_radius_m = 0.0;
  const Outcome fallback = Register(2, 1, unreachable);
  ASSERT_TRUE(global.result.ok() && fallback.result.ok());
  EXPECT_TRUE(fallback.report.probed);
  EXPECT_FALSE(fallback.report.probe_refined || fallback.report.searched_near_probe);
  EXPECT_NE(fallback.report.outcome(), TwinChoiceOutcome::kProbeRefined);
  EXPECT_EQ(fallback.result->target_T_source, global.result->target_T_source);
  EXPECT_EQ(fallback.report.outcome(), global.report.outcome());

  // Without the twin choice there is no probe, and so no probe start.
  PolicyOptions no_twin = on;
  no_twin.twin_choice.enabled = false;
  const Outcome plain = Register(2, 1, no_twin);
  ASSERT_TRUE(plain.result.ok());
  EXPECT_FALSE(plain.report.probed || plain.report.probe_refined);
  EXPECT_GT(plain.result->fgr.mutual_matches, 0u);
}

// When the probe's placement is refused as it stands (here: a threshold no fit reaches),
// it and its turns are refined before any registration; the placement itself, which fits,
// wins that comparison, so the answer is the probe start and is not counted as turned.
// Without turns the placement goes on to the search's crop instead.
TEST_F(TwinChoiceTest, TheProbeStartTriesTheTurnsBeforeAnySearch) {
  PolicyOptions strict;
  strict.inc_probe_start.enabled = true;
  strict.inc_probe_start.min_fitness = 1.0;
  // The probe alone: its other draws would join the screening and may win it
  // (TheProbesOtherDrawsJoinItsTurns); here the turns' own counts are checked.
  strict.inc_probe_start.draws = 1;
  const Outcome turns = Register(2, 1, strict);
  ASSERT_TRUE(turns.result.ok()) << turns.result.status().ToString();
  EXPECT_GE(turns.report.probe_start_fitness, 0.0);
  EXPECT_GE(turns.report.probe_turns_fitness, strict.inc_probe_start.turn_min_fitness);
  EXPECT_TRUE(turns.report.probe_refined);
  EXPECT_FALSE(turns.report.probe_turned) << "the placement itself fits best";
  EXPECT_FALSE(turns.report.searched_near_probe);
  EXPECT_EQ(turns.result->attempts, strict.inc_probe_start.turns + strict.inc_probe_start.draws);
  EXPECT_EQ(turns.result->answer_attempt, 1);
  EXPECT_EQ(turns.result->fgr.mutual_matches, 0u) << "no registration ran";
  EXPECT_TRUE(turns.placement.success) << HowFarOff(turns.placement);
  // The steps that ran are timed, the one that did not is not.
  EXPECT_GT(turns.report.placement_ms, 0.0);
  EXPECT_GT(turns.report.turns_ms, 0.0);
  EXPECT_EQ(turns.report.search_crop_ms, 0.0);

  strict.inc_probe_start.turns = 0;
  const Outcome no_turns = Register(2, 1, strict);
  ASSERT_TRUE(no_turns.result.ok()) << no_turns.result.status().ToString();
  EXPECT_LT(no_turns.report.probe_turns_fitness, 0.0) << "not tried";
  EXPECT_FALSE(no_turns.report.probe_refined);
  EXPECT_GE(no_turns.report.search_crop_refine_fitness, 0.0) << "the placement alone goes on to the search's crop";
  EXPECT_EQ(no_turns.report.turns_ms, 0.0);
  EXPECT_GT(no_turns.report.search_crop_ms, 0.0);
}

// The probe's other noise draws: on validation episode 180 (two twins) the probe stands
// where neither its placement (0.69) nor its turns fit, and with the probe alone the
// request goes on to the searches; a later draw of the same probe places the object on the
// instructed twin, where it fits, and that is the start, with no registration. The extra
// draws leave the probe itself as it was (the batch does not change a draw).
TEST_F(TwinChoiceTest, TheProbesOtherDrawsJoinItsTurns) {
  PolicyOptions one;
  one.inc_probe_start.draws = 1;
  const Outcome alone = Register(2, 180, one);
  ASSERT_TRUE(alone.result.ok()) << alone.result.status().ToString();
  EXPECT_FALSE(alone.report.probe_refined);
  EXPECT_LT(alone.report.probe_turns_fitness, one.inc_probe_start.turn_min_fitness);
  EXPECT_EQ(alone.report.probe_draw, 0);

  PolicyOptions four;
  four.inc_probe_start.draws = 4;
  const Outcome drawn = Register(2, 180, four);
  ASSERT_TRUE(drawn.result.ok()) << drawn.result.status().ToString();
  EXPECT_TRUE(drawn.report.probe_refined);
  EXPECT_GT(drawn.report.probe_draw, 0);
  EXPECT_FALSE(drawn.report.probe_turned) << "a draw's own placement, not a turn";
  EXPECT_FALSE(drawn.report.searched_near_probe || drawn.report.search_crop_refined);
  EXPECT_EQ(drawn.result->fgr.mutual_matches, 0u) << "no registration ran";
  EXPECT_EQ(drawn.result->attempts, four.inc_probe_start.turns + four.inc_probe_start.draws);
  EXPECT_EQ(drawn.result->answer_attempt, four.inc_probe_start.turns + 1 + drawn.report.probe_draw);
  EXPECT_GE(drawn.result->fitness, four.inc_probe_start.turn_min_fitness);
  EXPECT_TRUE(drawn.placement.success) << HowFarOff(drawn.placement);
  EXPECT_EQ(drawn.report.probe_start_fitness, alone.report.probe_start_fitness);
  EXPECT_EQ(drawn.report.probe.position, alone.report.probe.position);
  EXPECT_EQ(drawn.report.probe.orientation.coeffs(), alone.report.probe.orientation.coeffs());
}

// The confirmation as the twin choice runs it: a placement taken below its threshold is
// screened against its half turn and the other draws on the same crop, and kept unless one
// of them fits better, with no registration. On validation episode 1 (two twins) the
// probe's placement is right, so the confirmation (threshold 1: every placement) keeps it or
// a draw that fits it better. That a placement half a turn off is replaced by its half turn
// is ProbeStartTest.TheConfirmationReplacesAPlacementOnlyWithOneThatFitsBetter: with the
// served model no validation episode's probe is taken half a turn off any more (none in
// 4000 two-twin episodes, docs/predictor.md, "Stage 21f").
TEST_F(TwinChoiceTest, AConfirmedPlacementKeepsItsPlaceWithNoRegistration) {
  const PolicyOptions unconfirmed;
  ASSERT_EQ(unconfirmed.inc_probe_start.confirm_below_fitness, 0.0);
  const Outcome taken = Register(2, 1, unconfirmed);
  ASSERT_TRUE(taken.result.ok()) << taken.result.status().ToString();
  EXPECT_TRUE(taken.report.probe_refined);
  EXPECT_FALSE(taken.report.probe_confirmed);
  ASSERT_TRUE(taken.placement.success) << HowFarOff(taken.placement);
  PolicyOptions confirming;
  confirming.inc_probe_start.confirm_below_fitness = 1.0;
  ASSERT_LT(taken.result->fitness, confirming.inc_probe_start.confirm_below_fitness);

  const Outcome confirmed = Register(2, 1, confirming);
  ASSERT_TRUE(confirmed.result.ok()) << confirmed.result.status().ToString();
  EXPECT_TRUE(confirmed.report.probe_refined);
  EXPECT_TRUE(confirmed.report.probe_confirmed);
  EXPECT_FALSE(confirmed.report.probe_turned) << "the half turn of a right placement fits worse";
  EXPECT_EQ(confirmed.report.probe_start_fitness, taken.report.probe_start_fitness);
  EXPECT_GE(confirmed.result->fitness, taken.result->fitness);
  EXPECT_EQ(confirmed.result->fgr.mutual_matches, 0u) << "no registration ran";
  EXPECT_TRUE(confirmed.placement.success) << HowFarOff(confirmed.placement);
}

// When neither the placement nor its turns fit on their small crops, the better of them is
// refined again on the search's crop: taken there when it fits, with no registration, and
// the search runs only when it does not.
TEST_F(TwinChoiceTest, TheLocalAnswerOnTheSearchCropComesBeforeTheSearch) {
  PolicyOptions strict;
  strict.inc_probe_start.min_fitness = 1.0;
  strict.inc_probe_start.turn_min_fitness = 1.0;
  const Outcome again = Register(2, 1, strict);
  ASSERT_TRUE(again.result.ok()) << again.result.status().ToString();
  EXPECT_TRUE(again.report.search_crop_refined && again.report.near_probe_kept);
  EXPECT_FALSE(again.report.probe_refined || again.report.searched_near_probe);
  EXPECT_GE(again.report.search_crop_refine_fitness, strict.inc_probe_start.search_crop_refine_min_fitness);
  EXPECT_EQ(again.result->fitness, again.report.search_crop_refine_fitness);
  EXPECT_EQ(again.result->fgr.mutual_matches, 0u) << "no registration ran";
  EXPECT_GT(again.result->target_points, strict.inc_probe_start.points) << "every point of the search's crop";
  EXPECT_TRUE(again.report.compared) << "the twin choice follows";
  EXPECT_TRUE(again.placement.success) << HowFarOff(again.placement);

  strict.inc_probe_start.search_crop_refine_min_fitness = 1.0;
  const Outcome searched = Register(2, 1, strict);
  ASSERT_TRUE(searched.result.ok()) << searched.result.status().ToString();
  EXPECT_GE(searched.report.search_crop_refine_fitness, 0.0) << "tried";
  EXPECT_FALSE(searched.report.search_crop_refined);
  EXPECT_TRUE(searched.report.searched_near_probe);
  EXPECT_GT(searched.result->fgr.mutual_matches, 0u) << "the registration ran";
  EXPECT_EQ(searched.result->target_points, again.result->target_points) << "on the same crop";
}

// The episodes above, where the geometric registration lands on the other twin (episode 3,
// two twins) or half a turn off (episode 2), are placed on the instructed twin and turn by
// the served policy too, whichever way its probe start goes (within 2 cm and 30 deg: the
// choice is about the twin and the turn; the last centimetre is the denoiser's).
TEST_F(TwinChoiceTest, TheServedPolicyPlacesTheHardEpisodesOnTheInstructedTwinAndTurn) {
  for (const auto& [copies, index] : {std::pair{2, std::uint64_t{3}}, std::pair{1, std::uint64_t{2}}}) {
    const Outcome served = Register(copies, index, PolicyOptions{});
    ASSERT_TRUE(served.result.ok()) << served.result.status().ToString();
    EXPECT_LT(served.placement.position_error_m, 0.02) << "copies " << copies << ", episode " << index << ", "
                                                       << TwinChoiceOutcomeName(served.report.outcome());
    EXPECT_LT(served.placement.rotation_error_rad, 30.0 * M_PI / 180.0)
        << "copies " << copies << ", episode " << index << ", " << TwinChoiceOutcomeName(served.report.outcome());
  }
}

TEST(TwinChoiceOptionsTest, ABadValueNamesTheField) {
  TwinChoiceOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.probe_steps = 0;
  EXPECT_NE(o.Validate().message().find("twin_choice.probe_steps"), std::string::npos);
  o = {};
  o.crop_radius_m = -1;
  EXPECT_NE(o.Validate().message().find("twin_choice.crop_radius_m"), std::string::npos);
  o = {};
  o.disagreement_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(o.Validate().message().find("twin_choice.disagreement_m"), std::string::npos);
  PolicyOptions p;
  p.twin_choice.min_relative_fitness = 3;
  EXPECT_NE(p.Validate(100).message().find("twin_choice.min_relative_fitness"), std::string::npos);
  o = {};
  o.turn_disagreement_deg = 190;
  EXPECT_NE(o.Validate().message().find("twin_choice.turn_disagreement_deg"), std::string::npos);
  o = {};
  o.turn_min_relative_fitness = -0.1;
  EXPECT_NE(o.Validate().message().find("twin_choice.turn_min_relative_fitness"), std::string::npos);
}

}  // namespace
}  // namespace adpro
