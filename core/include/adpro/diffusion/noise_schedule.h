// Noise schedules and the DDPM / DDIM reverse steps of diffusers (ALGORITHMS.md §4.1), in
// double precision on flat vectors. T = num_train_timesteps; timesteps are 0-based.
#pragma once
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "adpro/status.h"

namespace adpro {

enum class BetaSchedule { kLinear, kScaledLinear, kSquaredCosCapV2 };
StatusOr<BetaSchedule> ParseBetaSchedule(const std::string& name);

struct NoiseScheduleOptions {
  int num_train_timesteps = 100;
  BetaSchedule beta_schedule = BetaSchedule::kSquaredCosCapV2;
  double beta_start = 1e-4;  // linear and scaled_linear only
  double beta_end = 0.02;
  bool clip_sample = true;   // clamp x0 to [-1, 1]
  Status Validate() const;
};

class NoiseSchedule {
 public:
  static StatusOr<NoiseSchedule> Create(const NoiseScheduleOptions& options);

  int steps() const { return static_cast<int>(betas_.size()); }
  double beta(int t) const { return betas_[static_cast<std::size_t>(t)]; }
  double alpha(int t) const { return 1.0 - beta(t); }
  double alpha_bar(int t) const { return alpha_bars_[static_cast<std::size_t>(t)]; }
  bool clip_sample() const { return clip_sample_; }

  // x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) noise.
  std::vector<float> AddNoise(const std::vector<float>& x0, const std::vector<float>& noise, int t) const;
  // Tweedie / epsilon parameterization: x0 = (x_t - sqrt(1 - abar_t) eps) / sqrt(abar_t),
  // clamped to [-1, 1] when clip_sample.
  std::vector<float> PredictX0(const std::vector<float>& x_t, const std::vector<float>& eps, int t) const;

  // The timesteps a sampler visits: SamplerTimesteps (adpro/pipeline/denoise_job.h).

  // One DDPM step from t to t_prev < t (fixed_small variance; t_prev < 0 means the clean
  // sample). With t_prev = t - 1 it is exactly diffusers' full-chain step; with a stride it
  // is the posterior q(x_{t_prev} | x_t, x0) with alpha = abar_t / abar_prev (diffusers >=
  // 0.12 "prev_timestep"). `noise` is N(0, I) of x's size, unused for the last step.
  // Also returns the step's mean and std for guidance (DSG).
  struct StepResult {
    std::vector<float> sample;  // x_{t-1}
    std::vector<float> mean;
    std::vector<float> x0;      // the (clipped) clean estimate used
    double std = 0;             // sigma_t of the step
  };
  StepResult DdpmStep(const std::vector<float>& x_t, const std::vector<float>& eps, int t, int t_prev,
                      const std::vector<float>& noise) const;
  // One DDIM step from t to t_prev (t_prev < 0 means "to the clean sample": abar = 1).
  StepResult DdimStep(const std::vector<float>& x_t, const std::vector<float>& eps, int t, int t_prev,
                      double eta, const std::vector<float>& noise) const;

 private:
  std::vector<double> betas_, alpha_bars_;
  bool clip_sample_ = true;
};

// N(0, I) draws of `count` floats from a seeded generator (portable: adpro/random.h).
std::vector<float> GaussianNoise(std::size_t count, std::mt19937_64& rng);

}  // namespace adpro
