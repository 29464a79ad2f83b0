// adpro-bench-inc: INC's registration (the held object onto the scene) on place-twin
// episodes, with the server's policy, per stage: what one request's registration costs.
//
//   adpro-bench-inc --split validation --episodes 100 --copies 1,2 --threads 1
//
// Each episode is registered once, without a feature cache (every cloud is new, as for a
// robot whose gripper holds a different object each time). Prints medians and p90/p99
// per stage, how often the retry ran and how often the result was a usable INC start
// (fitness >= the policy's inc_min_fitness); --json writes them with the per-episode rows.
//
// With --model, what the server runs per request instead (RegisterAndChooseTwin: the
// network's probe, the probe start, the registration when that does not fit, the twin and
// turn choice): the stages are then those of the answer's own registration, "probe" is the
// probe's encode and steps, and "inc" the whole call.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/logging.h"
#include "adpro/percentile.h"
#include "adpro/pipeline/inc_registration.h"
#include "adpro/pipeline/policy.h"
#include "adpro/pipeline/policy_config.h"
#include "adpro/pipeline/twin_choice.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/task/place_twin.h"

int main(int argc, char** argv) {
  CLI::App app{"INC registration per stage on place-twin episodes"};
  std::string policy_config = ADPRO_DEFAULT_POLICY_CONFIG;
  std::string split_name = "validation";
  int episodes = 100;
  std::uint64_t first = 0;
  std::vector<int> copies_list = {1};
  int threads = 1;
  int repeats = 1;
  std::optional<double> voxel, normal_radius, feature_radius;
  std::optional<int> max_attempts;
  std::string json_path, log_level = "warn", model_dir;
  std::optional<bool> probe_start;
  app.add_option("--log-level", log_level, std::string("log level (debug: per-phase feature times): ") + adpro::LogLevelNames())
      ->capture_default_str();
  app.add_option("--policy-config", policy_config, "server config whose policy: section is used")->capture_default_str();
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--episodes", episodes, "episodes per copies value")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--first", first, "index of the first episode in the split")->capture_default_str();
  app.add_option("--copies", copies_list, "twins in the scene: 1, 2 or both")->capture_default_str()->delimiter(',');
  app.add_option("--threads", threads, "registration threads (the server gives each registration one)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--repeats", repeats,
                 "runs per episode, each with its own policy seed (the server draws one per call "
                 "when the client sends none, as adpro load does)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--voxel", voxel, "override: registration voxel grid in meters");
  app.add_option("--normal-radius", normal_radius, "override: normal radius in meters");
  app.add_option("--feature-radius", feature_radius, "override: FPFH radius in meters");
  app.add_option("--max-attempts", max_attempts, "override: refined answers at most");
  app.add_option("--json", json_path, "write the summary and the per-episode rows as JSON");
  app.add_option("--model", model_dir, "model version folder: time the server's whole INC (probe, probe start, choices)");
  app.add_option("--probe-start", probe_start, "override: the policy's probe_start (with --model)");
  CLI11_PARSE(app, argc, argv);
  if (adpro::Status s = adpro::SetLogLevel(log_level); !s.ok()) {
    std::fprintf(stderr, "adpro-bench-inc: --log-level: %s\n", s.message().c_str());
    return 2;
  }

  auto policy = adpro::ReadPolicyFromServerConfig(policy_config);
  if (!policy.ok()) {
    std::fprintf(stderr, "adpro-bench-inc: %s\n", policy.status().message().c_str());
    return 2;
  }
  adpro::PolicyOptions options = *policy;
  if (voxel) options.registration.voxel_size_m = *voxel;
  if (normal_radius) options.registration.features.normal_radius_m = *normal_radius;
  if (feature_radius) options.registration.features.feature_radius_m = *feature_radius;
  if (max_attempts) options.registration.max_attempts = *max_attempts;
  if (probe_start) options.inc_probe_start.enabled = *probe_start;
  options.registration.features.threads = threads;
  options.registration.fgr.threads = threads;
  options.registration.refinement.threads = threads;
  auto split = adpro::task::ParseSplit(split_name);
  if (!split.ok()) {
    std::fprintf(stderr, "adpro-bench-inc: --split: %s\n", split.status().message().c_str());
    return 2;
  }
  const adpro::task::SeedRange range = adpro::task::SplitSeeds(*split);
  std::shared_ptr<const adpro::NoisePredictor> model;
  std::optional<adpro::NoiseSchedule> schedule;
  if (!model_dir.empty()) {
    auto loaded = adpro::NoisePredictor::Load(model_dir);
    if (!loaded.ok()) {
      std::fprintf(stderr, "adpro-bench-inc: %s\n", loaded.status().ToString().c_str());
      return 2;
    }
    model = *loaded;
    auto created = adpro::ScheduleForModel(model->config());
    if (!created.ok()) {
      std::fprintf(stderr, "adpro-bench-inc: %s\n", created.status().ToString().c_str());
      return 2;
    }
    schedule = *created;
  }

  struct Stage {
    const char* name;
    std::vector<double> ms;
  };
  std::vector<Stage> stages = {{"features", {}}, {"matching", {}}, {"fgr", {}}, {"refine", {}}, {"total", {}},
                               {"probe", {}}, {"inc", {}}};
  int retried = 0, usable = 0, failed = 0, n = 0, probe_started = 0;
  std::vector<double> source_points, target_points;
  nlohmann::json rows = nlohmann::json::array();
  for (int copies : copies_list) {
    adpro::task::PlaceTwinOptions task_options;
    task_options.copies = copies;
    for (int e = 0; e < episodes; ++e) {
      auto episode = adpro::task::GeneratePlaceTwin(task_options, range.begin + first + static_cast<std::uint64_t>(e));
      if (!episode.ok()) {
        std::fprintf(stderr, "adpro-bench-inc: %s\n", episode.status().ToString().c_str());
        return 1;
      }
      adpro::PolicyInput input{episode->gripper, episode->scene, episode->instruction,
                               episode->world_T_gripper_current, episode->gripper_width_current_m};
      for (int repeat = 0; repeat < repeats; ++repeat) {
        adpro::PolicyOptions o = options;
        // The first run as adpro-eval seeds it; the others far from any episode's seed.
        o.seed = episode->seed + 1 + static_cast<std::uint64_t>(repeat) * 0x9E3779B97F4A7C15ull;
        adpro::TwinChoiceReport report;
        const auto t0 = std::chrono::steady_clock::now();
        auto r = model == nullptr ? adpro::RegisterForInc(input, o, nullptr) : [&] {
          const adpro::NetworkClouds clouds = adpro::SubsampleForNetwork(input, model->config(), o.seed);
          return adpro::RegisterAndChooseTwin(input, o, *model, *schedule, clouds.scene, clouds.gripper, nullptr, &report);
        }();
        const double inc_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        ++n;
        probe_started += report.probe_refined;
        if (!r.ok()) {
          ++failed;
          rows.push_back(
              {{"seed", episode->seed}, {"repeat", repeat}, {"copies", copies}, {"error", r.status().message()}});
          continue;
        }
        const double t[] = {r->time_ms.features, r->time_ms.matching, r->time_ms.fgr, r->time_ms.refine,
                            r->time_ms.total, report.probe_ms, inc_ms};
        for (std::size_t k = 0; k < stages.size(); ++k) stages[k].ms.push_back(t[k]);
        retried += r->attempts > 1;
        usable += r->fitness >= o.inc_min_fitness;
        source_points.push_back(static_cast<double>(r->source_points));
        target_points.push_back(static_cast<double>(r->target_points));
        rows.push_back({{"seed", episode->seed}, {"repeat", repeat}, {"copies", copies}, {"features_ms", t[0]},
                        {"matching_ms", t[1]}, {"fgr_ms", t[2]}, {"refine_ms", t[3]}, {"total_ms", t[4]}, {"probe_ms", t[5]}, {"inc_ms", t[6]},
                        {"twin_choice", adpro::TwinChoiceOutcomeName(report.outcome())}, {"attempts", r->attempts},
                        {"fitness", r->fitness}, {"source_points", r->source_points}, {"target_points", r->target_points},
                        {"probe_turned", report.probe_turned}, {"probe_draw", report.probe_draw},
                        {"probe_start_fitness", report.probe_start_fitness},
                        {"probe_turns_fitness", report.probe_turns_fitness},
                        {"searched_near_probe", report.searched_near_probe}, {"near_probe_kept", report.near_probe_kept},
                        {"search_crop_refined", report.search_crop_refined},
                        {"search_crop_refine_fitness", report.search_crop_refine_fitness},
                        {"placement_ms", report.placement_ms}, {"turns_ms", report.turns_ms},
                        {"search_crop_ms", report.search_crop_ms},
                        {"twin_searched", report.searched}, {"turn_checked", report.turn_checked}});
      }
    }
  }
  nlohmann::json summary = {{"episodes", n}, {"failed", failed}, {"retried", retried}, {"usable", usable},
                            {"model", model_dir}, {"probe_start", !model_dir.empty() && options.inc_probe_start.enabled},
                            {"probe_start_taken", probe_started},
                            {"threads", threads}, {"policy_config", policy_config},
                            {"voxel_m", options.registration.voxel_size_m},
                            {"normal_radius_m", options.registration.features.normal_radius_m},
                            {"feature_radius_m", options.registration.features.feature_radius_m},
                            {"median_source_points", adpro::Percentile(source_points, 0.5)},
                            {"median_target_points", adpro::Percentile(target_points, 0.5)}};
  std::printf("| stage | p50 ms | p90 ms | p99 ms |\n|---|---|---|---|\n");
  for (Stage& s : stages) {
    const double p50 = adpro::Percentile(s.ms, 0.5), p90 = adpro::Percentile(s.ms, 0.9), p99 = adpro::Percentile(s.ms, 0.99);
    std::printf("| %s | %.2f | %.2f | %.2f |\n", s.name, p50, p90, p99);
    summary[s.name] = {{"p50_ms", p50}, {"p90_ms", p90}, {"p99_ms", p99}};
  }
  std::printf("\n%d episodes: %d retried, %d usable (fitness >= %.2f), %d failed; median points: source %.0f, target %.0f\n",
              n, retried, usable, options.inc_min_fitness, failed, summary["median_source_points"].get<double>(),
              summary["median_target_points"].get<double>());
  if (model != nullptr) std::printf("probe start taken in %d of %d\n", probe_started, n);
  if (!json_path.empty()) std::ofstream(json_path) << nlohmann::json{{"summary", summary}, {"rows", rows}}.dump(1) << "\n";
  return failed == n ? 1 : 0;
}
