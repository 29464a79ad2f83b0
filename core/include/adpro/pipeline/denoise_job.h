// One request's walk down the noise schedule, one predictor step at a time. The batcher
// collects Input() of every active job, runs one batched NoisePredictor::Step, and hands
// each job its output (Advance); jobs start and finish independently, so requests can join
// and leave a running batch at step boundaries.
//
// A job's result depends only on its own inputs and seed: its noise comes from its own
// generator, never from the batch.
#pragma once
#include <cstdint>
#include <random>
#include <vector>

#include "adpro/diffusion/noise_schedule.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/status.h"

namespace adpro {

enum class SamplerKind { kDdpm, kDdim };

struct SamplerOptions {
  SamplerKind sampler = SamplerKind::kDdpm;
  int steps = 100;        // predictor evaluations
  double ddim_eta = 0.0;  // DDIM only: 0 deterministic, 1 DDPM-like
  // Diffusion starts at timestep start_step - 1 (start_step in [1, T]); T = from pure noise.
  // 0 means T.
  int start_step = 0;
  Status Validate(int train_timesteps) const;
};

// The timesteps evaluated, in order: N values spaced T' // N apart below T' = start_step
// (diffusers' set_timesteps with T' in place of T). DDPM with N = T is the full chain.
std::vector<int> SamplerTimesteps(int train_timesteps, const SamplerOptions& options);

class DenoiseJob {
 public:
  // `x_start` (horizon x action_dim) is the sample at the first timestep: pure noise, or a
  // noised initial action (task-aware initialization). `seed` drives the job's own noise.
  DenoiseJob(const NoiseSchedule* schedule, const SamplerOptions& options, EncodedObservation context,
             std::vector<float> x_start, std::uint64_t seed);

  bool done() const { return index_ >= timesteps_.size(); }
  int timestep() const { return timesteps_[index_]; }
  int steps_run() const { return static_cast<int>(index_); }
  int steps_total() const { return static_cast<int>(timesteps_.size()); }
  StepInput Input() const { return {&context_, x_.data(), timestep()}; }

  // Applies the sampler's update with the predictor's output for Input().
  void Advance(const StepOutput& output);

  const std::vector<float>& sample() const { return x_; }    // the action once done()
  const std::vector<float>& width() const { return width_; }  // last predicted width
  const NoiseSchedule::StepResult& last_step() const { return last_; }
  const EncodedObservation& context() const { return context_; }
  std::mt19937_64& rng() { return rng_; }
  // Replaces the current sample (guidance writes its corrected x_{t-1} here).
  void set_sample(std::vector<float> x) { x_ = std::move(x); }

 private:
  const NoiseSchedule* schedule_;
  SamplerOptions options_;
  EncodedObservation context_;
  std::vector<int> timesteps_;
  std::size_t index_ = 0;
  std::vector<float> x_, width_;
  NoiseSchedule::StepResult last_;
  std::mt19937_64 rng_;
};

// Runs every job to completion, batching all unfinished jobs into each predictor step.
Status RunToCompletion(const NoisePredictor& predictor, std::vector<DenoiseJob*> jobs);

}  // namespace adpro
