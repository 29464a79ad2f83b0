// adpro-eval: benchmark B3 (../shared/BENCHMARKS.md) — the policy on place-twin episodes,
// one configuration after another on the same episodes, each request run alone (batch 1)
// so that its time is the latency a robot would see.
//
//   adpro-eval --split test --episodes 500 --copies 1,2
//       --configs ddpm100,ddim10,ddim25,adp3,adp3-noinc --out docs/benchmarks/policy
//
// The policy is the one adpro-server serves: the `policy:` section of --policy (or
// --policy-config; deploy/server.yaml by default, whose values are core's defaults); the
// --inc-*, --guidance-* and --step-size flags override single knobs of it.
//
// Configuration names: ddpm<N>, ddim<N> (vanilla, from pure noise), adp<N> (INC + OG +
// SGC on DDPM) with optional suffixes -noinc, -noog, -nosgc, -paper, -dsg (the guided step),
// and "registration" (the registered pose itself, no diffusion). A configuration may set its
// own knobs after colons, e.g. adp3-nosgc:step_size=10 or adp3-noog:inc_start=20:inc_min_fitness=0.5
// (keys: step_size, guidance_rate, inc_start, inc_min_fitness), so that an ablation's knob
// is swept on the same episodes and registrations as the method it is compared with.
// Tune on --split validation; report on test.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/pipeline/inc_registration.h"
#include "adpro/pipeline/policy.h"
#include "adpro/usable_cpus.h"
#include "adpro/pipeline/policy_config.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/task/place_twin.h"
#include "eval/configuration.h"

namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Wilson score interval for a binomial proportion at 95%.
std::pair<double, double> Wilson(int successes, int n) {
  if (n == 0) return {0, 0};
  const double z = 1.959963984540054, p = static_cast<double>(successes) / n;
  const double denom = 1 + z * z / n;
  const double center = (p + z * z / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / denom;
  return {std::max(0.0, center - half), std::min(1.0, center + half)};
}

double Ms(Clock::time_point since) { return std::chrono::duration<double, std::milli>(Clock::now() - since).count(); }

using StatusOrActions = adpro::StatusOr<std::vector<adpro::PolicyAction>>;

// The "registration" configuration's answer: the registered gripper pose (the current pose
// when the registration failed). No denoising runs for it, so its time is the registration's.
StatusOrActions RegisteredAction(const adpro::StatusOr<adpro::RegistrationResult>& r, const adpro::PolicyInput& input) {
  adpro::PolicyAction registered;
  registered.world_T_gripper =
      r.ok() ? adpro::RegisteredGripperPose(*r, input.world_T_gripper_current) : input.world_T_gripper_current;
  return std::vector<adpro::PolicyAction>{registered};
}

struct Outcome {
  std::string config;
  int copies = 1;
  std::uint64_t seed = 0;
  double position_error_m = 0, rotation_error_deg = 0, time_ms = 0;
  bool success = false, inc_used = false;
  // The episode's INC registration (shared by its configurations): how the twin choice ended,
  // the answer's fitness, and the probe start's (< 0 when not run).
  std::string twin_choice = "not_probed";
  double inc_fitness = 0.0, probe_start_fitness = -1.0;
  double probe_position_error_m = -1.0, probe_rotation_error_deg = -1.0;  // the probe's placement (< 0: no probe)
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Benchmark B3: the policy on place-twin episodes"};
  std::string model_dir = ADPRO_DEFAULT_MODEL_DIR;
  std::string split_name = "test";
  int episodes = 100;
  std::uint64_t first = 0;
  std::vector<int> copies_list = {1};
  std::vector<std::string> config_names = {"ddpm100", "ddim10", "ddim25", "adp3"};
  std::string out_dir;
  // The policy is the server's (the `policy:` section of its config); each flag below
  // overrides one knob of it, for studies on the validation split.
  std::string policy_config = ADPRO_DEFAULT_POLICY_CONFIG;
  struct Overrides {
    std::optional<int> inc_start, max_attempts, max_feature_neighbors;
    std::optional<std::size_t> guidance_points_n;
    std::optional<double> inc_min_fitness, guidance_rate, step_size, palm_z, normal_radius, feature_radius, voxel,
        retry_below;
    std::optional<bool> self_filter, twin_choice, twin_turns;
    std::optional<int> twin_probe_steps;
    std::optional<double> twin_disagreement, twin_crop_radius, twin_exclusion, twin_min_relative_fitness;
    std::optional<double> twin_turn_disagreement, twin_turn_min_relative_fitness;
    std::optional<bool> probe_start;
    std::optional<std::size_t> probe_start_points;
    std::optional<int> probe_start_draws;
    std::optional<double> probe_start_crop_margin, probe_start_min_fitness, probe_search_radius, probe_search_min_fitness;
    std::optional<double> probe_start_confirm_below;
    std::optional<int> probe_start_turns, probe_start_turn_screen_iterations;
    std::optional<std::size_t> probe_start_turn_screen_points;
    std::optional<double> probe_start_turn_min_fitness;
    std::optional<std::size_t> registration_points;
  } over;
  std::string chamfer = "gripper-to-scene";
  app.add_option("--model", model_dir, "model version folder")->capture_default_str();
  app.add_option("--policy,--policy-config", policy_config, "server config whose policy: section is evaluated")
      ->capture_default_str();
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--episodes", episodes, "episodes per configuration and copies")->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--first", first, "index of the first episode in the split")->capture_default_str();
  app.add_option("--copies", copies_list, "twins in the scene: 1, 2 or both")->capture_default_str()->delimiter(',');
  app.add_option("--configs", config_names, "configurations (see the header of eval_main.cc)")
      ->capture_default_str()->delimiter(',');
  app.add_option("--inc-start", over.inc_start, "override: INC start step M (of T)");
  app.add_option("--inc-min-fitness", over.inc_min_fitness, "override: registration fitness below which to start from noise");
  app.add_option("--guidance-rate", over.guidance_rate, "override: DSG guidance rate");
  app.add_option("--guidance-points", over.guidance_points_n, "override: gripper points the Chamfer guidance moves");
  app.add_option("--step-size", over.step_size, "override: guided step without SGC");
  app.add_option("--chamfer", chamfer, "gripper-to-scene, symmetric or robust")->capture_default_str()
      ->check(CLI::IsMember({"gripper-to-scene", "symmetric", "robust"}));
  app.add_option("--inc-self-filter", over.self_filter, "override: drop the gripper's fingers and palm before registering");
  app.add_option("--inc-palm-z", over.palm_z, "override: self-filter palm underside, gripper frame");
  app.add_option("--inc-normal-radius", over.normal_radius, "override: normal radius (0 = derived)");
  app.add_option("--inc-feature-radius", over.feature_radius, "override: FPFH radius (0 = derived)");
  app.add_option("--inc-max-feature-neighbors", over.max_feature_neighbors,
                 "override: nearest neighbours kept inside the FPFH radius");
  app.add_option("--inc-voxel", over.voxel, "override: registration voxel grid (0 = off)");
  app.add_option("--inc-registration-points", over.registration_points, "override: points kept per cloud (0 = all)");
  app.add_option("--inc-max-attempts", over.max_attempts, "override: refined registration answers at most (1 = FGR's only)");
  app.add_option("--inc-retry-below-fitness", over.retry_below, "override: try other registration answers below this fitness");
  app.add_option("--twin-choice", over.twin_choice, "override: the model's probe chooses between look-alike objects");
  app.add_option("--twin-probe-steps", over.twin_probe_steps, "override: DDIM steps of the twin choice's probe");
  app.add_option("--twin-disagreement", over.twin_disagreement, "override: probe distance (m) that starts a second search");
  app.add_option("--twin-crop-radius", over.twin_crop_radius, "override: the second search's radius (m) around the probe");
  app.add_option("--twin-exclusion", over.twin_exclusion, "override: scene points this near (m) the first placement are left out");
  app.add_option("--twin-min-relative-fitness", over.twin_min_relative_fitness,
                 "override: the second answer's fitness must reach this x the first's");
  app.add_option("--twin-turns", over.twin_turns, "override: the probe also chooses between the answer and the object turned");
  app.add_option("--twin-turn-disagreement", over.twin_turn_disagreement,
                 "override: probe rotation (deg) from the answer's that tries the turned answers");
  app.add_option("--twin-turn-min-relative-fitness", over.twin_turn_min_relative_fitness,
                 "override: a turned answer's fitness must reach this x the answer's");
  app.add_option("--probe-start", over.probe_start,
                 "override: INC from the probe's placement refined locally, the registration only when it fits badly");
  app.add_option("--probe-start-crop-margin", over.probe_start_crop_margin,
                 "override: the local refinement sees the scene within this (m) of the probe's placed object");
  app.add_option("--probe-start-min-fitness", over.probe_start_min_fitness,
                 "override: the locally refined fitness that makes it INC's start");
  app.add_option("--probe-start-confirm-below", over.probe_start_confirm_below,
                 "override: a placement taken below this fitness is screened against its half turn and the other draws (0 = off)");
  app.add_option("--probe-start-points", over.probe_start_points,
                 "override: points per cloud for the local refinement (0 = the registration's)");
  app.add_option("--probe-start-draws", over.probe_start_draws,
                 "override: the probe's noise draws; the others' placements are screened with its turns (1 = the probe only)");
  app.add_option("--probe-search-radius", over.probe_search_radius,
                 "override: when it does not fit, register within this (m) of the probe first (0 = off)");
  app.add_option("--probe-search-min-fitness", over.probe_search_min_fitness,
                 "override: that registration's fitness that keeps it");
  app.add_option("--probe-start-turns", over.probe_start_turns,
                 "override: when it does not fit, try the placement turned about the vertical at this many angles (0 = off)");
  app.add_option("--probe-start-turn-min-fitness", over.probe_start_turn_min_fitness,
                 "override: the best turn's fitness that makes it INC's start");
  app.add_option("--probe-start-turn-screen-points", over.probe_start_turn_screen_points,
                 "override: source points per screening of a turned start");
  app.add_option("--probe-start-turn-screen-iterations", over.probe_start_turn_screen_iterations,
                 "override: outer iterations per screening of a turned start");
  app.add_option("--out", out_dir, "folder for results.csv, results.md and results.json");
  CLI11_PARSE(app, argc, argv);
  auto read_policy = adpro::ReadPolicyFromServerConfig(policy_config);
  if (!read_policy.ok()) {
    std::fprintf(stderr, "adpro-eval: --policy: %s\n", read_policy.status().message().c_str());
    return 2;
  }
  adpro::PolicyOptions base = *read_policy;
  const auto apply = [](const auto& value, auto* field) {
    if (value) *field = *value;
  };
  apply(over.inc_start, &base.inc_start_step);
  apply(over.inc_min_fitness, &base.inc_min_fitness);
  apply(over.guidance_rate, &base.guidance.guidance_rate);
  apply(over.guidance_points_n, &base.guidance_points);
  apply(over.step_size, &base.guidance.step_size);
  apply(over.self_filter, &base.inc_self_filter.enabled);
  apply(over.palm_z, &base.inc_self_filter.palm_underside_z_m);
  apply(over.normal_radius, &base.registration.features.normal_radius_m);
  apply(over.feature_radius, &base.registration.features.feature_radius_m);
  apply(over.voxel, &base.registration.voxel_size_m);
  apply(over.max_feature_neighbors, &base.registration.features.max_feature_neighbors);
  apply(over.registration_points, &base.registration.num_points);
  apply(over.max_attempts, &base.registration.max_attempts);
  apply(over.retry_below, &base.registration.retry_below_fitness);
  apply(over.twin_choice, &base.twin_choice.enabled);
  apply(over.twin_probe_steps, &base.twin_choice.probe_steps);
  apply(over.twin_disagreement, &base.twin_choice.disagreement_m);
  apply(over.twin_crop_radius, &base.twin_choice.crop_radius_m);
  apply(over.twin_exclusion, &base.twin_choice.exclusion_m);
  apply(over.twin_min_relative_fitness, &base.twin_choice.min_relative_fitness);
  apply(over.twin_turns, &base.twin_choice.turns);
  apply(over.twin_turn_disagreement, &base.twin_choice.turn_disagreement_deg);
  apply(over.twin_turn_min_relative_fitness, &base.twin_choice.turn_min_relative_fitness);
  apply(over.probe_start, &base.inc_probe_start.enabled);
  apply(over.probe_start_crop_margin, &base.inc_probe_start.crop_margin_m);
  apply(over.probe_start_min_fitness, &base.inc_probe_start.min_fitness);
  apply(over.probe_start_confirm_below, &base.inc_probe_start.confirm_below_fitness);
  apply(over.probe_start_points, &base.inc_probe_start.points);
  apply(over.probe_start_draws, &base.inc_probe_start.draws);
  apply(over.probe_search_radius, &base.inc_probe_start.search_radius_m);
  apply(over.probe_search_min_fitness, &base.inc_probe_start.search_min_fitness);
  apply(over.probe_start_turns, &base.inc_probe_start.turns);
  apply(over.probe_start_turn_min_fitness, &base.inc_probe_start.turn_min_fitness);
  apply(over.probe_start_turn_screen_points, &base.inc_probe_start.turn_screen_points);
  apply(over.probe_start_turn_screen_iterations, &base.inc_probe_start.turn_screen_iterations);
  base.chamfer.variant = chamfer == "symmetric" ? adpro::ChamferVariant::kSymmetric
                         : chamfer == "robust"  ? adpro::ChamferVariant::kRobust
                                                : adpro::ChamferVariant::kGripperToScene;

  auto split = adpro::task::ParseSplit(split_name);
  if (!split.ok()) {
    std::fprintf(stderr, "adpro-eval: --split: %s\n", split.status().message().c_str());
    return 2;
  }
  std::vector<adpro::eval::Configuration> configs;
  for (const std::string& name : config_names) {
    auto c = adpro::eval::ParseConfiguration(name, base);
    if (!c.ok()) {
      std::fprintf(stderr, "adpro-eval: --configs: %s\n", c.status().message().c_str());
      return 2;
    }
    configs.push_back(*c);
  }
  auto loaded = adpro::NoisePredictor::Load(model_dir);
  if (!loaded.ok()) {
    std::fprintf(stderr, "adpro-eval: %s\n", loaded.status().ToString().c_str());
    return 1;
  }
  const adpro::NoisePredictor& model = **loaded;
  const adpro::PredictorConfig& cfg = model.config();
  auto created = adpro::ScheduleForModel(cfg);
  if (!created.ok()) {
    std::fprintf(stderr, "adpro-eval: %s\n", created.status().ToString().c_str());
    return 1;
  }
  const adpro::NoiseSchedule schedule = *created;
  for (const adpro::eval::Configuration& c : configs) {
    if (auto s = c.options.Validate(schedule.steps()); !s.ok()) {
      std::fprintf(stderr, "adpro-eval: configuration %s: %s\n", c.name.c_str(), s.message().c_str());
      return 2;
    }
  }
  const bool any_inc = std::any_of(configs.begin(), configs.end(), [](const adpro::eval::Configuration& c) { return c.options.use_inc; });

  std::vector<Outcome> outcomes;
  const adpro::task::SeedRange range = adpro::task::SplitSeeds(*split);
  const int total = episodes * static_cast<int>(copies_list.size());
  int done = 0;
  const auto started = Clock::now();
  adpro::FeatureCache cache;
  int twin_probed = 0, twin_searched = 0, twin_switched = 0, turn_checked = 0, turned = 0, probe_refined = 0, probe_turned = 0,
      probe_other_draw = 0, probe_confirmed = 0, searched_near_probe = 0, near_probe_kept = 0, search_crop_refined = 0;
  for (const int copies : copies_list) {
    adpro::task::PlaceTwinOptions task_options;
    task_options.copies = copies;
    for (int e = 0; e < episodes; ++e) {
      auto episode = adpro::task::GeneratePlaceTwin(task_options, range.begin + first + static_cast<std::uint64_t>(e));
      if (!episode.ok()) {
        std::fprintf(stderr, "adpro-eval: %s\n", episode.status().ToString().c_str());
        return 1;
      }
      adpro::PolicyInput input{episode->gripper, episode->scene, episode->instruction,
                               episode->world_T_gripper_current, episode->gripper_width_current_m};
      const std::uint64_t seed = episode->seed + 1;
      // One registration per episode, shared by the configurations; its time is charged to
      // every configuration that uses INC.
      adpro::PrecomputedRegistration registration;
      double registration_ms = 0;
      if (any_inc) {
        adpro::PolicyOptions o = base;
        o.seed = seed;
        const auto t0 = Clock::now();
        const adpro::NetworkClouds clouds = adpro::SubsampleForNetwork(input, cfg, seed);
        const adpro::TwinChoiceReport& choice = registration.twin_choice;
        registration.result = adpro::RegisterAndChooseTwin(input, o, model, schedule, clouds.scene, clouds.gripper,
                                                           &cache, &registration.twin_choice);
        twin_probed += choice.probed;
        twin_searched += choice.searched;
        twin_switched += choice.switched;
        turn_checked += choice.turn_checked;
        turned += choice.turned;
        probe_refined += choice.probe_refined;
        probe_turned += choice.probe_turned;
        probe_other_draw += choice.probe_draw > 0;
        probe_confirmed += choice.probe_confirmed;
        searched_near_probe += choice.searched_near_probe;
        near_probe_kept += choice.near_probe_kept;
        search_crop_refined += choice.search_crop_refined;
        registration_ms = Ms(t0);
      }
      for (const adpro::eval::Configuration& c : configs) {
        adpro::PolicyOptions options = c.options;
        options.seed = seed;
        const auto t0 = Clock::now();
        auto prepared = adpro::PrepareRequest(input, options, cfg, schedule, nullptr, &registration);
        if (!prepared.ok()) {
          std::fprintf(stderr, "adpro-eval: %s\n", prepared.status().ToString().c_str());
          return 1;
        }
        StatusOrActions actions = adpro::Internal("not run");
        if (c.registration_only) {
          actions = RegisteredAction(registration.result, input);
        } else {
          // As in the server (AdpExecutor::Start): a request whose twin choice encoded the
          // observation already is not encoded again.
          adpro::EncodedObservation context = prepared->twin_choice.context;
          if (!context.valid()) {
            // One request at a time, as a server at concurrency 1: the encode on every core.
            auto contexts = model.Encode({{&prepared->scene_input, &prepared->gripper_input, &prepared->instruction,
                                           &prepared->world_T_gripper_current}},
                                         adpro::UsableCpuCount());
            if (!contexts.ok()) return 1;
            context = (*contexts)[0];
          }
          adpro::DenoiseJob job = adpro::MakeJob(*prepared, schedule, context, seed * 7 + 3);
          if (auto s = adpro::RunToCompletion(model, {&job}); !s.ok()) return 1;
          actions = adpro::FinishRequest(job, cfg);
        }
        const double elapsed = Ms(t0) + (options.use_inc ? registration_ms : 0.0);
        Outcome o{c.name, copies, episode->seed, INFINITY, 180, elapsed, false, prepared->inc_used};
        o.twin_choice = adpro::TwinChoiceOutcomeName(registration.twin_choice.outcome());
        o.inc_fitness = registration.result.ok() ? registration.result->fitness : 0.0;
        o.probe_start_fitness = registration.twin_choice.probe_start_fitness;
        if (registration.twin_choice.probed) {
          const auto p = adpro::task::EvaluatePlacement(*episode, registration.twin_choice.probe);
          o.probe_position_error_m = p.position_error_m;
          o.probe_rotation_error_deg = p.rotation_error_rad * 180 / M_PI;
        }
        if (actions.ok()) {
          const auto r = adpro::task::EvaluatePlacement(*episode, (*actions)[0].world_T_gripper);
          o.position_error_m = r.position_error_m;
          o.rotation_error_deg = r.rotation_error_rad * 180 / M_PI;
          o.success = r.success;
        }
        outcomes.push_back(o);
      }
      ++done;
      const int width = 30, filled = done * width / total;
      std::fprintf(stderr, "\r[%s%s] %d/%d episodes, %.0f s", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                   std::string(static_cast<std::size_t>(width - filled), '.').c_str(), done, total,
                   Ms(started) / 1000);
    }
  }
  std::fprintf(stderr, "\n");
  if (any_inc) {
    std::printf("twin choice: probed %d, searched again %d, switched %d, turns tried %d, turned %d, probe start "
                "taken %d (of them turned %d, from another draw %d, confirmed against their alternatives %d), local answer "
                "taken on the search's crop %d, registered near the probe %d (kept near the probe, either way: %d), of %d "
                "registrations\n",
                twin_probed, twin_searched, twin_switched, turn_checked, turned, probe_refined, probe_turned,
                probe_other_draw, probe_confirmed, search_crop_refined, searched_near_probe, near_probe_kept, total);
  }

  // Summary per (copies, configuration).
  nlohmann::json rows = nlohmann::json::array();
  std::ostringstream md;
  md << "| copies | configuration | success | 95% interval | median position error | median rotation error | "
        "median time per action | INC used |\n|---|---|---|---|---|---|---|---|\n";
  for (const int copies : copies_list) {
    for (const adpro::eval::Configuration& c : configs) {
      std::vector<double> pos, rot, time;
      int successes = 0, n = 0, inc = 0;
      for (const Outcome& o : outcomes) {
        if (o.copies != copies || o.config != c.name) continue;
        pos.push_back(o.position_error_m);
        rot.push_back(o.rotation_error_deg);
        time.push_back(o.time_ms);
        successes += o.success;
        inc += o.inc_used;
        ++n;
      }
      const auto [lo, hi] = Wilson(successes, n);
      char line[512];
      std::snprintf(line, sizeof(line), "| %d | %s | %.1f%% | %.1f-%.1f%% | %.2f cm | %.1f deg | %.1f ms | %.0f%% |\n",
                    copies, c.name.c_str(), 100.0 * successes / n, 100 * lo, 100 * hi, 100 * Median(pos), Median(rot),
                    Median(time), 100.0 * inc / n);
      md << line;
      rows.push_back({{"copies", copies}, {"config", c.name}, {"steps", c.options.sampler.steps},
                      {"episodes", n}, {"success", static_cast<double>(successes) / n}, {"success_low", lo},
                      {"success_high", hi}, {"median_position_error_m", Median(pos)},
                      {"median_rotation_error_deg", Median(rot)}, {"median_time_ms", Median(time)},
                      {"inc_used", static_cast<double>(inc) / n},
                      // This configuration's own knobs (its name may set them: "adp3-nosgc:step_size=30").
                      {"use_inc", c.options.use_inc}, {"use_og", c.options.use_og}, {"use_sgc", c.options.use_sgc},
                      {"inc_start", c.options.inc_start_step}, {"inc_min_fitness", c.options.inc_min_fitness},
                      {"guidance_rate", c.options.guidance.guidance_rate}, {"step_size", c.options.guidance.step_size}});
    }
  }
  std::printf("%s", md.str().c_str());
  if (!out_dir.empty()) {
    std::filesystem::create_directories(out_dir);
    std::ofstream csv(std::filesystem::path(out_dir) / "results.csv");
    csv << "config,copies,seed,position_error_m,rotation_error_deg,success,inc_used,time_ms,twin_choice,inc_fitness,"
           "probe_start_fitness,probe_position_error_m,probe_rotation_error_deg\n";
    for (const Outcome& o : outcomes) {
      csv << o.config << "," << o.copies << "," << o.seed << "," << o.position_error_m << "," << o.rotation_error_deg
          << "," << o.success << "," << o.inc_used << "," << o.time_ms << "," << o.twin_choice << "," << o.inc_fitness
          << "," << o.probe_start_fitness << "," << o.probe_position_error_m << "," << o.probe_rotation_error_deg
          << "\n";
    }
    std::ofstream(std::filesystem::path(out_dir) / "results.md") << md.str();
    nlohmann::json settings = {{"model", model_dir}, {"split", split_name}, {"first", first}, {"episodes", episodes},
                               {"inc_start", base.inc_start_step}, {"inc_min_fitness", base.inc_min_fitness},
                               {"guidance_rate", base.guidance.guidance_rate}, {"step_size", base.guidance.step_size},
                               {"guidance_points", base.guidance_points}, {"policy_config", policy_config},
                               {"inc_self_filter", base.inc_self_filter.enabled},
                               {"registration_voxel_m", base.registration.voxel_size_m},
                               {"registration_points", base.registration.num_points},
                               {"registration_normal_radius_m", base.registration.features.normal_radius_m},
                               {"registration_feature_radius_m", base.registration.features.feature_radius_m},
                               {"registration_max_attempts", base.registration.max_attempts},
                               {"registration_retry_below_fitness", base.registration.retry_below_fitness},
                               {"chamfer", chamfer}};
    std::ofstream(std::filesystem::path(out_dir) / "results.json") << nlohmann::json{{"settings", settings}, {"rows", rows}}.dump(2) << "\n";
  }
  return 0;
}
