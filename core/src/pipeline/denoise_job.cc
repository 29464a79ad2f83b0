#include "adpro/pipeline/denoise_job.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace adpro {

Status SamplerOptions::Validate(int train_timesteps) const {
  if (steps < 1 || steps > train_timesteps) {
    return InvalidArgument("num_steps must be in [1, " + std::to_string(train_timesteps) + "], got " + std::to_string(steps));
  }
  if (start_step < 0 || start_step > train_timesteps) {
    return InvalidArgument("start_step must be in [0, " + std::to_string(train_timesteps) + "], got " +
                           std::to_string(start_step));
  }
  const int top = start_step == 0 ? train_timesteps : start_step;
  if (steps > top) {
    return InvalidArgument("num_steps (" + std::to_string(steps) + ") must not exceed start_step (" + std::to_string(top) + ")");
  }
  if (!(ddim_eta >= 0.0 && ddim_eta <= 1.0)) return InvalidArgument("ddim_eta must be in [0, 1]");
  return Status::Ok();
}

std::vector<int> SamplerTimesteps(int train_timesteps, const SamplerOptions& options) {
  const int top = options.start_step == 0 ? train_timesteps : options.start_step;
  const int n = std::clamp(options.steps, 1, top);
  const int ratio = top / n;
  std::vector<int> t;
  for (int i = n - 1; i >= 0; --i) t.push_back(i * ratio);
  return t;
}

DenoiseJob::DenoiseJob(const NoiseSchedule* schedule, const SamplerOptions& options, EncodedObservation context,
                       std::vector<float> x_start, std::uint64_t seed)
    : schedule_(schedule),
      options_(options),
      context_(std::move(context)),
      timesteps_(SamplerTimesteps(schedule->steps(), options)),
      x_(std::move(x_start)),
      rng_(seed) {}

Status GuidanceOptions::Validate() const {
  if (!(guidance_rate >= 0.0 && guidance_rate <= 1.0)) return InvalidArgument("guidance_rate must be in [0, 1]");
  // The additive step multiplies a Chamfer gradient of about 1e-3 (m²): steps of 10-100 are
  // where "without SGC" moves the sample at all (docs/policy.md, "Tuned ablations"); the
  // bound only keeps it finite.
  if (!(step_size >= 0.0 && step_size <= 1000.0)) return InvalidArgument("guidance step_size must be in [0, 1000]");
  return Status::Ok();
}

void DenoiseJob::SetGuidance(const ChamferGuidance* guidance, const GuidanceOptions& options) {
  guidance_ = guidance;
  guidance_options_ = options;
}

void DenoiseJob::Advance(const StepOutput& output) {
  const int t = timesteps_[index_];
  const int t_prev = index_ + 1 < timesteps_.size() ? timesteps_[index_ + 1] : -1;
  const std::vector<float> noise = GaussianNoise(x_.size(), rng_);
  last_ = options_.sampler == SamplerKind::kDdpm
              ? schedule_->DdpmStep(x_, output.eps, t, t_prev, noise)
              : schedule_->DdimStep(x_, output.eps, t, t_prev, options_.ddim_eta, noise);
  x_ = last_.sample;
  width_ = output.width;
  ++index_;
  if (guidance_ == nullptr) return;

  // g: the Chamfer gradient at a0_hat, one 9-D block per action of the horizon.
  const std::size_t dim = x_.size();
  std::vector<double> g(dim, 0.0);
  for (std::size_t offset = 0; offset + kActionDim <= dim; offset += kActionDim) {
    auto value = guidance_->Evaluate(last_.x0.data() + offset);
    if (!value.ok()) return;
    for (int k = 0; k < kActionDim; ++k) g[offset + static_cast<std::size_t>(k)] = value->gradient[k];
  }
  double g_norm = 0.0;
  for (const double v : g) g_norm += v * v;
  g_norm = std::sqrt(g_norm);
  if (!(g_norm > 0.0) || !std::isfinite(g_norm)) return;
  const double radius = std::sqrt(static_cast<double>(dim)) * last_.std;
  switch (guidance_options_.step) {
    case GuidanceStep::kAdditive: {
      const double scale = guidance_options_.step_size / std::sqrt(schedule_->alpha_bar(t));
      for (std::size_t i = 0; i < dim; ++i) x_[i] = static_cast<float>(x_[i] - scale * g[i]);
      break;
    }
    case GuidanceStep::kPaper: {
      if (radius <= 0.0) return;  // the last step is deterministic: nothing to constrain
      for (std::size_t i = 0; i < dim; ++i) x_[i] = static_cast<float>(x_[i] - radius * g[i] / g_norm);
      break;
    }
    case GuidanceStep::kDsg: {
      if (radius <= 0.0) return;
      const double rate = guidance_options_.guidance_rate;
      std::vector<double> mix(dim);
      double mix_norm = 0.0;
      for (std::size_t i = 0; i < dim; ++i) {
        const double d_sample = static_cast<double>(last_.sample[i]) - last_.mean[i];
        const double d_star = -radius * g[i] / g_norm;
        mix[i] = d_sample + rate * (d_star - d_sample);
        mix_norm += mix[i] * mix[i];
      }
      mix_norm = std::sqrt(mix_norm) + 1e-8;
      for (std::size_t i = 0; i < dim; ++i) x_[i] = static_cast<float>(last_.mean[i] + radius * mix[i] / mix_norm);
      break;
    }
  }
  ++guided_steps_;
}

Status RunToCompletion(const NoisePredictor& predictor, std::vector<DenoiseJob*> jobs) {
  std::vector<StepInput> inputs;
  std::vector<StepOutput> outputs;
  std::vector<DenoiseJob*> active;
  while (true) {
    active.clear();
    inputs.clear();
    for (DenoiseJob* job : jobs) {
      if (!job->done()) {
        active.push_back(job);
        inputs.push_back(job->Input());
      }
    }
    if (active.empty()) return Status::Ok();
    if (Status s = predictor.Step(inputs, &outputs); !s.ok()) return s;
    for (std::size_t i = 0; i < active.size(); ++i) active[i]->Advance(outputs[i]);
  }
}

}  // namespace adpro
