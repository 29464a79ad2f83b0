#include "adpro/pipeline/denoise_job.h"

#include <gtest/gtest.h>

#include "adpro/cloud/subsample.h"
#include "adpro/task/place_twin.h"

namespace adpro {
namespace {

TEST(SamplerTimestepsTest, SpacesStepsBelowTheStart) {
  SamplerOptions o;
  o.steps = 100;
  const auto full = SamplerTimesteps(100, o);  // DDPM's full chain: 99 .. 0
  ASSERT_EQ(full.size(), 100u);
  EXPECT_EQ(full.front(), 99);
  EXPECT_EQ(full.back(), 0);
  o.sampler = SamplerKind::kDdim;
  o.steps = 10;
  EXPECT_EQ(SamplerTimesteps(100, o), (std::vector<int>{90, 80, 70, 60, 50, 40, 30, 20, 10, 0}));
  o.start_step = 40;
  o.steps = 4;
  EXPECT_EQ(SamplerTimesteps(100, o), (std::vector<int>{30, 20, 10, 0}));
  o.steps = 50;
  EXPECT_FALSE(o.Validate(100).ok());
  o.start_step = 101;
  EXPECT_FALSE(o.Validate(100).ok());
}

// A request's result must not depend on the other requests of its batch.
TEST(DenoiseJobTest, SameResultAloneAndInsideABatchOfSixteen) {
  auto model = NoisePredictor::Load(ADPRO_DEFAULT_MODEL_DIR);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const PredictorConfig& cfg = (*model)->config();
  auto schedule = NoiseSchedule::Create({});
  ASSERT_TRUE(schedule.ok());
  std::vector<task::Episode> episodes;
  std::vector<PointCloud> scenes, grippers;
  for (int i = 0; i < 16; ++i) {
    episodes.push_back(*task::GeneratePlaceTwin({}, 1'000'000 + static_cast<std::uint64_t>(i)));
    scenes.push_back(RandomSubsample(episodes.back().scene, static_cast<std::size_t>(cfg.scene_points), 1));
    grippers.push_back(RandomSubsample(episodes.back().gripper, static_cast<std::size_t>(cfg.gripper_points), 2));
  }
  std::vector<Observation> observations;
  for (int i = 0; i < 16; ++i) {
    observations.push_back({&scenes[static_cast<std::size_t>(i)], &grippers[static_cast<std::size_t>(i)],
                            &episodes[static_cast<std::size_t>(i)].instruction,
                            &episodes[static_cast<std::size_t>(i)].world_T_gripper_current});
  }
  SamplerOptions options;
  options.sampler = SamplerKind::kDdpm;
  options.steps = 10;
  const auto run = [&](const std::vector<Observation>& batch, std::vector<int> steps_per_job) {
    auto contexts = (*model)->Encode(batch);
    EXPECT_TRUE(contexts.ok());
    std::vector<DenoiseJob> jobs;
    jobs.reserve(batch.size());
    for (std::size_t i = 0; i < batch.size(); ++i) {
      SamplerOptions o = options;
      o.steps = steps_per_job[i];
      std::mt19937_64 rng(99 + (batch.size() == 1 ? 3 : i));
      jobs.emplace_back(&*schedule, o, (*contexts)[i], GaussianNoise(9, rng), 1234 + (batch.size() == 1 ? 3 : i));
    }
    std::vector<DenoiseJob*> pointers;
    for (auto& j : jobs) pointers.push_back(&j);
    EXPECT_TRUE(RunToCompletion(**model, pointers).ok());
    std::vector<std::vector<float>> out;
    for (auto& j : jobs) out.push_back(j.sample());
    return out;
  };
  // Mixed step counts: jobs leave the batch at different times.
  std::vector<int> steps(16, 10);
  for (int i = 0; i < 16; ++i) steps[static_cast<std::size_t>(i)] = 5 + i % 6;
  const auto together = run(observations, steps);
  const auto alone = run({observations[3]}, {steps[3]});
  ASSERT_EQ(alone.size(), 1u);
  EXPECT_EQ(alone[0], together[3]);
}

}  // namespace
}  // namespace adpro
