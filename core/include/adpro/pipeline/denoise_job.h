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

#include "adpro/diffusion/chamfer_guidance.h"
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

// Observation guidance after each stochastic step, on Tweedie's clean estimate a0_hat
// (ALGORITHMS.md §0, §2). g = d L(a0_hat) / d a, with the network's Jacobian left out
// (d a0_hat / d a_t ~ I / sqrt(abar_t)); the radius r = sqrt(d) sigma_t uses d = the
// request's own action size (action_dim x horizon) rather than the paper's batch-wide d,
// so that a request's result never depends on its batch: the paper's d grows with the
// batch, which changes every request's step when another request joins.
enum class GuidanceStep {
  kAdditive,  // "without SGC": a = a~ - step_size * g / sqrt(abar_t)
  kPaper,     // SGC as the paper writes it: a = a~ - r g / |g|
  kDsg,       // DSG: mean + r * normalize(d_sample + rate (d_star - d_sample)), d_star = -r g/|g|
};

struct GuidanceOptions {
  GuidanceStep step = GuidanceStep::kDsg;
  double guidance_rate = 1.0;  // kDsg: 0 = plain sampling, 1 = pure descent step of length r (tuned on validation)
  double step_size = 0.01;     // kAdditive
  Status Validate() const;
};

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

  // Observation guidance for this job (nullptr: none). The guidance must outlive the job.
  void SetGuidance(const ChamferGuidance* guidance, const GuidanceOptions& options);

  // Applies the sampler's update (and the guidance) with the predictor's output for Input().
  // A failed guidance evaluation (a degenerate 6-D rotation) skips guidance for that step.
  void Advance(const StepOutput& output);
  int guided_steps() const { return guided_steps_; }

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
  const ChamferGuidance* guidance_ = nullptr;
  GuidanceOptions guidance_options_;
  int guided_steps_ = 0;
};

// Runs every job to completion, batching all unfinished jobs into each predictor step.
Status RunToCompletion(const NoisePredictor& predictor, std::vector<DenoiseJob*> jobs);

}  // namespace adpro
