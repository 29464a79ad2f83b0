// adpro-eval: runs the policy on place-twin episodes and reports placement success and
// errors (benchmark B3; this version covers the vanilla samplers).
//
//   adpro-eval --split test --episodes 500 --copies 1 --sampler ddpm --steps 100
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/cloud/subsample.h"
#include "adpro/geometry/action_normalization.h"
#include "adpro/pipeline/denoise_job.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/task/place_twin.h"

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Evaluate the policy on place-twin episodes"};
  std::string model_dir = ADPRO_DEFAULT_MODEL_DIR;
  std::string split_name = "test";
  int episodes = 100;
  std::uint64_t first = 0;
  int copies = 1;
  std::string sampler = "ddpm";
  int steps = 100;
  double eta = 0.0;
  int batch = 64;
  std::string csv_path, json_path;
  app.add_option("--model", model_dir, "model version folder")->capture_default_str();
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--episodes", episodes, "episodes to run")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--first", first, "index of the first episode in the split")->capture_default_str();
  app.add_option("--copies", copies, "twins in the scene (1 or 2)")->capture_default_str()->check(CLI::Range(1, 2));
  app.add_option("--sampler", sampler, "ddpm or ddim")->capture_default_str()->check(CLI::IsMember({"ddpm", "ddim"}));
  app.add_option("--steps", steps, "denoising steps")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--eta", eta, "DDIM eta")->capture_default_str();
  app.add_option("--batch", batch, "episodes denoised together")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--csv", csv_path, "per-episode results as CSV");
  app.add_option("--json", json_path, "summary as JSON");
  CLI11_PARSE(app, argc, argv);

  auto split = adpro::task::ParseSplit(split_name);
  if (!split.ok()) {
    std::fprintf(stderr, "adpro-eval: --split: %s\n", split.status().message().c_str());
    return 2;
  }
  auto loaded = adpro::NoisePredictor::Load(model_dir);
  if (!loaded.ok()) {
    std::fprintf(stderr, "adpro-eval: %s\n", loaded.status().ToString().c_str());
    return 1;
  }
  const adpro::NoisePredictor& model = **loaded;
  const adpro::PredictorConfig& cfg = model.config();
  adpro::NoiseScheduleOptions schedule_options;
  schedule_options.num_train_timesteps = cfg.schedule.num_train_timesteps;
  schedule_options.beta_schedule = *adpro::ParseBetaSchedule(cfg.schedule.beta_schedule);
  schedule_options.beta_start = cfg.schedule.beta_start;
  schedule_options.beta_end = cfg.schedule.beta_end;
  schedule_options.clip_sample = cfg.schedule.clip_sample;
  auto schedule = adpro::NoiseSchedule::Create(schedule_options);
  if (!schedule.ok()) {
    std::fprintf(stderr, "adpro-eval: %s\n", schedule.status().ToString().c_str());
    return 1;
  }
  adpro::SamplerOptions sampler_options;
  sampler_options.sampler = sampler == "ddpm" ? adpro::SamplerKind::kDdpm : adpro::SamplerKind::kDdim;
  sampler_options.steps = steps;
  sampler_options.ddim_eta = eta;
  if (auto s = sampler_options.Validate(schedule->steps()); !s.ok()) {
    std::fprintf(stderr, "adpro-eval: %s\n", s.message().c_str());
    return 2;
  }

  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    csv << "seed,copies,position_error_m,rotation_error_deg,success,time_ms\n";
  }
  std::vector<double> position_errors, rotation_errors, times_ms;
  int successes = 0;
  const adpro::task::SeedRange range = adpro::task::SplitSeeds(*split);
  adpro::task::PlaceTwinOptions task_options;
  task_options.copies = copies;
  for (int begin = 0; begin < episodes; begin += batch) {
    const int count = std::min(batch, episodes - begin);
    std::vector<adpro::task::Episode> batch_episodes;
    std::vector<adpro::PointCloud> scenes, grippers;
    for (int i = 0; i < count; ++i) {
      auto e = adpro::task::GeneratePlaceTwin(task_options, range.begin + first + static_cast<std::uint64_t>(begin + i));
      if (!e.ok()) {
        std::fprintf(stderr, "adpro-eval: %s\n", e.status().ToString().c_str());
        return 1;
      }
      scenes.push_back(adpro::RandomSubsample(e->scene, static_cast<std::size_t>(cfg.scene_points), e->seed * 2 + 1));
      grippers.push_back(adpro::RandomSubsample(e->gripper, static_cast<std::size_t>(cfg.gripper_points), e->seed * 2 + 2));
      batch_episodes.push_back(std::move(*e));
    }
    const auto start = std::chrono::steady_clock::now();
    std::vector<adpro::Observation> observations;
    for (int i = 0; i < count; ++i) {
      observations.push_back({&scenes[static_cast<std::size_t>(i)], &grippers[static_cast<std::size_t>(i)],
                              &batch_episodes[static_cast<std::size_t>(i)].instruction});
    }
    auto contexts = model.Encode(observations);
    if (!contexts.ok()) {
      std::fprintf(stderr, "adpro-eval: %s\n", contexts.status().ToString().c_str());
      return 1;
    }
    std::vector<adpro::DenoiseJob> jobs;
    jobs.reserve(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i) {
      std::mt19937_64 rng(batch_episodes[static_cast<std::size_t>(i)].seed + 0x5eed);
      auto x = adpro::GaussianNoise(static_cast<std::size_t>(cfg.horizon * cfg.action_dim), rng);
      jobs.emplace_back(&*schedule, sampler_options, (*contexts)[static_cast<std::size_t>(i)], std::move(x), rng());
    }
    std::vector<adpro::DenoiseJob*> pointers;
    for (auto& j : jobs) pointers.push_back(&j);
    if (auto s = adpro::RunToCompletion(model, pointers); !s.ok()) {
      std::fprintf(stderr, "adpro-eval: %s\n", s.ToString().c_str());
      return 1;
    }
    const double elapsed_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / count;
    for (int i = 0; i < count; ++i) {
      const adpro::task::Episode& e = batch_episodes[static_cast<std::size_t>(i)];
      // The first action of the horizon is the place pose.
      auto pose = adpro::PoseFromAction(cfg.workspace, jobs[static_cast<std::size_t>(i)].sample().data());
      adpro::task::PlacementResult result;
      if (pose.ok()) {
        result = adpro::task::EvaluatePlacement(e, *pose);
      } else {
        result.position_error_m = INFINITY;
        result.rotation_error_rad = M_PI;
      }
      position_errors.push_back(result.position_error_m);
      rotation_errors.push_back(result.rotation_error_rad * 180 / M_PI);
      times_ms.push_back(elapsed_ms);
      successes += result.success;
      if (csv.is_open()) {
        csv << e.seed << "," << e.copies << "," << result.position_error_m << ","
            << result.rotation_error_rad * 180 / M_PI << "," << result.success << "," << elapsed_ms << "\n";
      }
    }
    std::fprintf(stderr, "\radpro-eval: %d/%d episodes", begin + count, episodes);
  }
  std::fprintf(stderr, "\n");
  const nlohmann::json summary = {
      {"model", model_dir}, {"split", split_name}, {"copies", copies}, {"episodes", episodes},
      {"sampler", sampler}, {"steps", steps},
      {"median_position_error_m", Median(position_errors)},
      {"median_rotation_error_deg", Median(rotation_errors)},
      {"success_rate", static_cast<double>(successes) / episodes},
      {"median_time_per_action_ms", Median(times_ms)}};
  std::printf("%s\n", summary.dump(2).c_str());
  if (!json_path.empty()) std::ofstream(json_path) << summary.dump(2) << "\n";
  return 0;
}
