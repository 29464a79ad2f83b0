#include "adpro/pipeline/denoise_job.h"

#include <algorithm>
#include <string>

namespace adpro {

Status SamplerOptions::Validate(int train_timesteps) const {
  if (steps < 1 || steps > train_timesteps) {
    return InvalidArgument("steps must be in [1, " + std::to_string(train_timesteps) + "], got " + std::to_string(steps));
  }
  if (start_step < 0 || start_step > train_timesteps) {
    return InvalidArgument("start_step must be in [0, " + std::to_string(train_timesteps) + "], got " +
                           std::to_string(start_step));
  }
  const int top = start_step == 0 ? train_timesteps : start_step;
  if (steps > top) {
    return InvalidArgument("steps (" + std::to_string(steps) + ") must not exceed start_step (" + std::to_string(top) + ")");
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
