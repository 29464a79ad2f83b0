#include "adpro/diffusion/noise_schedule.h"

#include <algorithm>
#include <cmath>

#include "adpro/random.h"

namespace adpro {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMaxBeta = 0.999;

double CosineAlphaBar(double s) {
  const double c = std::cos((s + 0.008) / 1.008 * kPi / 2);
  return c * c;
}

}  // namespace

StatusOr<BetaSchedule> ParseBetaSchedule(const std::string& name) {
  if (name == "linear") return BetaSchedule::kLinear;
  if (name == "scaled_linear") return BetaSchedule::kScaledLinear;
  if (name == "squaredcos_cap_v2") return BetaSchedule::kSquaredCosCapV2;
  return InvalidArgument("beta_schedule must be linear, scaled_linear or squaredcos_cap_v2, got '" + name + "'");
}

Status NoiseScheduleOptions::Validate() const {
  if (num_train_timesteps < 2 || num_train_timesteps > 10000) {
    return InvalidArgument("num_train_timesteps must be in [2, 10000]");
  }
  if (!(beta_start > 0 && beta_start < 1 && beta_end > 0 && beta_end < 1 && beta_start <= beta_end)) {
    return InvalidArgument("betas must satisfy 0 < beta_start <= beta_end < 1");
  }
  return Status::Ok();
}

StatusOr<NoiseSchedule> NoiseSchedule::Create(const NoiseScheduleOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  NoiseSchedule schedule;
  schedule.clip_sample_ = options.clip_sample;
  const int n = options.num_train_timesteps;
  schedule.betas_.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double f = n == 1 ? 0.0 : static_cast<double>(i) / (n - 1);  // linspace
    double beta = 0;
    switch (options.beta_schedule) {
      case BetaSchedule::kLinear: beta = options.beta_start + f * (options.beta_end - options.beta_start); break;
      case BetaSchedule::kScaledLinear: {
        const double root = std::sqrt(options.beta_start) + f * (std::sqrt(options.beta_end) - std::sqrt(options.beta_start));
        beta = root * root;
        break;
      }
      case BetaSchedule::kSquaredCosCapV2:
        beta = std::min(1.0 - CosineAlphaBar(static_cast<double>(i + 1) / n) / CosineAlphaBar(static_cast<double>(i) / n),
                        kMaxBeta);
        break;
    }
    schedule.betas_[static_cast<std::size_t>(i)] = beta;
  }
  schedule.alpha_bars_.resize(schedule.betas_.size());
  double product = 1.0;
  for (std::size_t i = 0; i < schedule.betas_.size(); ++i) {
    product *= 1.0 - schedule.betas_[i];
    schedule.alpha_bars_[i] = product;
  }
  return schedule;
}

std::vector<float> NoiseSchedule::AddNoise(const std::vector<float>& x0, const std::vector<float>& noise, int t) const {
  const double a = std::sqrt(alpha_bar(t));
  const double b = std::sqrt(1.0 - alpha_bar(t));
  std::vector<float> out(x0.size());
  for (std::size_t i = 0; i < x0.size(); ++i) out[i] = static_cast<float>(a * x0[i] + b * noise[i]);
  return out;
}

std::vector<float> NoiseSchedule::PredictX0(const std::vector<float>& x_t, const std::vector<float>& eps, int t) const {
  const double a = std::sqrt(alpha_bar(t));
  const double b = std::sqrt(1.0 - alpha_bar(t));
  std::vector<float> x0(x_t.size());
  for (std::size_t i = 0; i < x_t.size(); ++i) {
    double v = (x_t[i] - b * eps[i]) / a;
    if (clip_sample_) v = std::clamp(v, -1.0, 1.0);
    x0[i] = static_cast<float>(v);
  }
  return x0;
}

NoiseSchedule::StepResult NoiseSchedule::DdpmStep(const std::vector<float>& x_t, const std::vector<float>& eps, int t,
                                                  int t_prev, const std::vector<float>& noise) const {
  const double abar_t = alpha_bar(t);
  const double abar_prev = t_prev >= 0 ? alpha_bar(t_prev) : 1.0;
  const double alpha_step = abar_t / abar_prev;  // = alpha_t when t_prev = t - 1
  const double beta_step = 1.0 - alpha_step;
  StepResult r;
  r.x0 = PredictX0(x_t, eps, t);
  const double c0 = std::sqrt(abar_prev) * beta_step / (1.0 - abar_t);
  const double ct = std::sqrt(alpha_step) * (1.0 - abar_prev) / (1.0 - abar_t);
  r.std = t_prev >= 0 ? std::sqrt(std::max((1.0 - abar_prev) / (1.0 - abar_t) * beta_step, 1e-20)) : 0.0;
  r.mean.resize(x_t.size());
  r.sample.resize(x_t.size());
  for (std::size_t i = 0; i < x_t.size(); ++i) {
    const double mean = c0 * r.x0[i] + ct * x_t[i];
    r.mean[i] = static_cast<float>(mean);
    r.sample[i] = static_cast<float>(mean + (r.std > 0 ? r.std * noise[i] : 0.0));
  }
  return r;
}

NoiseSchedule::StepResult NoiseSchedule::DdimStep(const std::vector<float>& x_t, const std::vector<float>& eps, int t,
                                                  int t_prev, double eta, const std::vector<float>& noise) const {
  const double abar_t = alpha_bar(t);
  const double abar_prev = t_prev >= 0 ? alpha_bar(t_prev) : 1.0;  // set_alpha_to_one
  StepResult r;
  r.x0 = PredictX0(x_t, eps, t);
  const double variance = (1.0 - abar_prev) / (1.0 - abar_t) * (1.0 - abar_t / abar_prev);
  r.std = eta * std::sqrt(std::max(variance, 0.0));
  const double direction = std::sqrt(std::max(1.0 - abar_prev - r.std * r.std, 0.0));
  // With clipping, the "predicted epsilon" is re-derived from the clipped x0 (as DSG's
  // reference and diffusers >= 0.12 do), so that mean is consistent with x0.
  const double a = std::sqrt(abar_t);
  const double b = std::sqrt(1.0 - abar_t);
  r.mean.resize(x_t.size());
  r.sample.resize(x_t.size());
  for (std::size_t i = 0; i < x_t.size(); ++i) {
    const double eps_used = clip_sample_ ? (x_t[i] - a * r.x0[i]) / b : eps[i];
    const double mean = std::sqrt(abar_prev) * r.x0[i] + direction * eps_used;
    r.mean[i] = static_cast<float>(mean);
    r.sample[i] = static_cast<float>(mean + r.std * noise[i]);
  }
  return r;
}

std::vector<float> GaussianNoise(std::size_t count, std::mt19937_64& rng) {
  std::vector<float> out(count);
  for (float& v : out) v = static_cast<float>(StandardNormal(rng));
  return out;
}

}  // namespace adpro
