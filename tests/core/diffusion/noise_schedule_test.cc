#include "adpro/diffusion/noise_schedule.h"

#include <cmath>

#include <gtest/gtest.h>

namespace adpro {
namespace {

NoiseSchedule Make(BetaSchedule kind, int steps = 100, bool clip = true) {
  NoiseScheduleOptions o;
  o.beta_schedule = kind;
  o.num_train_timesteps = steps;
  o.clip_sample = clip;
  return *NoiseSchedule::Create(o);
}

TEST(NoiseScheduleTest, BetasFollowTheFormulas) {
  const double pi = 3.14159265358979323846;
  const auto abar = [&](double s) { return std::pow(std::cos((s + 0.008) / 1.008 * pi / 2), 2); };
  const NoiseSchedule cosine = Make(BetaSchedule::kSquaredCosCapV2);
  for (int i : {0, 1, 50, 98, 99}) {
    EXPECT_NEAR(cosine.beta(i), std::min(1 - abar((i + 1) / 100.0) / abar(i / 100.0), 0.999), 1e-15) << i;
  }
  EXPECT_DOUBLE_EQ(cosine.beta(99), 0.999);  // the cap
  const NoiseSchedule linear = Make(BetaSchedule::kLinear);
  EXPECT_DOUBLE_EQ(linear.beta(0), 1e-4);
  EXPECT_NEAR(linear.beta(99), 0.02, 1e-15);
  EXPECT_NEAR(linear.beta(33), 1e-4 + 33.0 / 99 * (0.02 - 1e-4), 1e-15);
  const NoiseSchedule scaled = Make(BetaSchedule::kScaledLinear);
  EXPECT_NEAR(scaled.beta(33), std::pow(std::sqrt(1e-4) + 33.0 / 99 * (std::sqrt(0.02) - std::sqrt(1e-4)), 2), 1e-15);
  double product = 1;
  for (int i = 0; i < 100; ++i) {
    product *= 1 - cosine.beta(i);
    EXPECT_NEAR(cosine.alpha_bar(i), product, 1e-15);
  }
}

TEST(NoiseScheduleTest, DdpmStepIsThePosteriorOfTheFormula) {
  const NoiseSchedule s = Make(BetaSchedule::kSquaredCosCapV2, 100, /*clip=*/false);
  const std::vector<float> x = {0.3f, -1.2f, 0.8f};
  const std::vector<float> eps = {0.5f, 0.1f, -0.7f};
  const std::vector<float> z = {1.0f, -1.0f, 0.5f};
  const int t = 40;
  const auto r = s.DdpmStep(x, eps, t, t - 1, z);
  const double ab = s.alpha_bar(t), abp = s.alpha_bar(t - 1), b = s.beta(t);
  const double var = (1 - abp) / (1 - ab) * b;
  for (int i = 0; i < 3; ++i) {
    const double x0 = (x[static_cast<std::size_t>(i)] - std::sqrt(1 - ab) * eps[static_cast<std::size_t>(i)]) / std::sqrt(ab);
    const double mean = std::sqrt(abp) * b / (1 - ab) * x0 + std::sqrt(1 - b) * (1 - abp) / (1 - ab) * x[static_cast<std::size_t>(i)];
    EXPECT_NEAR(r.mean[static_cast<std::size_t>(i)], mean, 1e-5);
    EXPECT_NEAR(r.sample[static_cast<std::size_t>(i)], mean + std::sqrt(var) * z[static_cast<std::size_t>(i)], 1e-5);
  }
  EXPECT_NEAR(r.std, std::sqrt(var), 1e-12);
  // The last step adds no noise.
  const auto last = s.DdpmStep(x, eps, 0, -1, z);
  EXPECT_EQ(last.sample, last.mean);
}

TEST(NoiseScheduleTest, ExactEpsilonTakesDdimToTheNoisedCleanSample) {
  const NoiseSchedule s = Make(BetaSchedule::kSquaredCosCapV2);
  const std::vector<float> x0 = {0.2f, -0.4f, 0.9f};
  const std::vector<float> eps = {1.1f, -0.3f, 0.4f};
  const auto x_t = s.AddNoise(x0, eps, 70);
  const auto r = s.DdimStep(x_t, eps, 70, 60, 0.0, {0, 0, 0});
  const auto expected = s.AddNoise(x0, eps, 60);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.sample[static_cast<std::size_t>(i)], expected[static_cast<std::size_t>(i)], 1e-5);
  const auto clean = s.DdimStep(x_t, eps, 70, -1, 0.0, {0, 0, 0});
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(clean.sample[static_cast<std::size_t>(i)], x0[static_cast<std::size_t>(i)], 1e-5);
}

TEST(NoiseScheduleTest, ClipsTheCleanEstimate) {
  const NoiseSchedule s = Make(BetaSchedule::kSquaredCosCapV2);
  const auto x0 = s.PredictX0({5.0f, -5.0f}, {0.0f, 0.0f}, 10);
  EXPECT_EQ(x0, (std::vector<float>{1.0f, -1.0f}));
}

TEST(NoiseScheduleTest, RefusesBadOptions) {
  NoiseScheduleOptions o;
  o.num_train_timesteps = 1;
  EXPECT_FALSE(NoiseSchedule::Create(o).ok());
  o = {};
  o.beta_start = 0.5;
  o.beta_end = 0.1;
  EXPECT_FALSE(NoiseSchedule::Create(o).ok());
  EXPECT_FALSE(ParseBetaSchedule("cosine").ok());
}

}  // namespace
}  // namespace adpro
