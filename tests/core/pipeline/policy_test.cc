#include "adpro/pipeline/policy.h"

#include <gtest/gtest.h>

#include "adpro/task/place_twin.h"

namespace adpro {
namespace {

class PolicyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = NoisePredictor::Load(ADPRO_DEFAULT_MODEL_DIR);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    model_ = *model;
    auto schedule = ScheduleForModel(model_->config());
    ASSERT_TRUE(schedule.ok());
    schedule_ = std::make_unique<NoiseSchedule>(*schedule);
    auto episode = task::GeneratePlaceTwin({}, 1'000'000);
    ASSERT_TRUE(episode.ok());
    episode_ = *episode;
    input_ = {episode_.gripper, episode_.scene, episode_.instruction, episode_.world_T_gripper_current,
              episode_.gripper_width_current_m};
  }

  // Runs one request to the end and returns the first action.
  StatusOr<PolicyAction> Run(const PolicyOptions& options, const PolicyInput& input) {
    auto prepared = PrepareRequest(input, options, model_->config(), *schedule_);
    if (!prepared.ok()) return prepared.status();
    auto contexts = model_->Encode(
        {{&prepared->scene_input, &prepared->gripper_input, &prepared->instruction, &prepared->world_T_gripper_current}});
    if (!contexts.ok()) return contexts.status();
    DenoiseJob job = MakeJob(*prepared, *schedule_, (*contexts)[0], options.seed);
    if (Status s = RunToCompletion(*model_, {&job}); !s.ok()) return s;
    auto actions = FinishRequest(job, model_->config());
    if (!actions.ok()) return actions.status();
    return (*actions)[0];
  }

  std::shared_ptr<const NoisePredictor> model_;
  std::unique_ptr<NoiseSchedule> schedule_;
  task::Episode episode_;
  PolicyInput input_;
};

TEST_F(PolicyTest, BadInputIsRefusedNamingTheField) {
  PolicyOptions options;
  PolicyInput bad = input_;
  bad.instruction.resize(7);
  auto status = PrepareRequest(bad, options, model_->config(), *schedule_).status();
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("instruction"), std::string::npos) << status.message();
  bad = input_;
  bad.scene.points.resize(20);
  status = PrepareRequest(bad, options, model_->config(), *schedule_).status();
  EXPECT_NE(status.message().find("scene"), std::string::npos) << status.message();
  bad = input_;
  bad.gripper.points[3].x() = std::nanf("");
  status = PrepareRequest(bad, options, model_->config(), *schedule_).status();
  EXPECT_NE(status.message().find("gripper"), std::string::npos) << status.message();
  options.sampler.steps = 50;
  options.inc_start_step = 40;
  status = PrepareRequest(input_, options, model_->config(), *schedule_).status();
  EXPECT_NE(status.message().find("inc_start_step"), std::string::npos) << status.message();
}

TEST_F(PolicyTest, IncStartsFromTheRegisteredPoseOrSaysWhyNot) {
  PolicyOptions options;
  options.use_og = false;
  auto prepared = PrepareRequest(input_, options, model_->config(), *schedule_);
  ASSERT_TRUE(prepared.ok()) << prepared.status().ToString();
  if (prepared->inc_used) {
    EXPECT_EQ(prepared->sampler.start_step, options.inc_start_step);
    EXPECT_TRUE(prepared->registration_ran);
    EXPECT_GE(prepared->registration.fitness, options.inc_min_fitness);
  } else {
    EXPECT_FALSE(prepared->inc_note.empty());
    EXPECT_EQ(prepared->sampler.start_step, 0);
  }
  // A fitness threshold above 1 can never be met: always the full-noise start, reported.
  options.inc_min_fitness = 1.0;
  prepared = PrepareRequest(input_, options, model_->config(), *schedule_);
  ASSERT_TRUE(prepared.ok());
  EXPECT_FALSE(prepared->inc_used);
  EXPECT_NE(prepared->inc_note.find("full-noise start"), std::string::npos) << prepared->inc_note;
}

// Validation episode `index` with `copies` twins, prepared with `options` (seeded as
// adpro-eval seeds it) and the network for the probe.
StatusOr<PreparedRequest> PrepareEpisode(int copies, std::uint64_t index, PolicyOptions options,
                                         const std::shared_ptr<const NoisePredictor>& model,
                                         const NoiseSchedule& schedule) {
  task::PlaceTwinOptions task_options;
  task_options.copies = copies;
  auto episode = task::GeneratePlaceTwin(task_options, 1'000'000 + index);
  if (!episode.ok()) return episode.status();
  const PolicyInput input{episode->gripper, episode->scene, episode->instruction, episode->world_T_gripper_current,
                          episode->gripper_width_current_m};
  options.seed = episode->seed + 1;
  return PrepareRequest(input, options, model->config(), schedule, nullptr, nullptr, model.get());
}

// The reply's INC note says which start was used when the local answer was taken on the
// search's crop (validation episode 1 with two twins, the probe's own crops made to refuse).
TEST_F(PolicyTest, TheIncNoteNamesTheLocalAnswerOnTheSearchCrop) {
  PolicyOptions options;
  options.inc_probe_start.min_fitness = 1.0;
  options.inc_probe_start.turn_min_fitness = 1.0;
  auto prepared = PrepareEpisode(2, 1, options, model_, *schedule_);
  ASSERT_TRUE(prepared.ok()) << prepared.status().ToString();
  ASSERT_TRUE(prepared->inc_used) << prepared->inc_note;
  EXPECT_TRUE(prepared->twin_choice.search_crop_refined);
  EXPECT_NE(prepared->inc_note.find("within the search radius of the probe"), std::string::npos) << prepared->inc_note;
}

// ... and when the start is another noise draw of the probe (validation episode 180 with
// two twins: twin_choice_test.cc, TheProbesOtherDrawsJoinItsTurns).
TEST_F(PolicyTest, TheIncNoteNamesAnotherDrawOfTheProbe) {
  auto prepared = PrepareEpisode(2, 180, PolicyOptions{}, model_, *schedule_);
  ASSERT_TRUE(prepared.ok()) << prepared.status().ToString();
  ASSERT_TRUE(prepared->inc_used) << prepared->inc_note;
  EXPECT_GT(prepared->twin_choice.probe_draw, 0);
  EXPECT_NE(prepared->inc_note.find("another noise draw of the model's probe"), std::string::npos)
      << prepared->inc_note;
}

TEST_F(PolicyTest, SameSeedSameActionAndGuidanceChangesIt) {
  PolicyOptions options;
  options.sampler.steps = 10;
  options.use_inc = false;
  options.seed = 5;
  auto a = Run(options, input_);
  auto b = Run(options, input_);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->world_T_gripper.Matrix(), b->world_T_gripper.Matrix());
  options.use_og = false;
  auto unguided = Run(options, input_);
  ASSERT_TRUE(unguided.ok());
  EXPECT_NE(a->world_T_gripper.Matrix(), unguided->world_T_gripper.Matrix());
  EXPECT_GT(a->gripper_width_m, 0.0);
}

}  // namespace
}  // namespace adpro
