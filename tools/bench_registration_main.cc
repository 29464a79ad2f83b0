// adpro-bench-registration: benchmark B1's adpro side, in process. Generates the seeded
// synthetic pairs from the real scans, registers each with the given options, and prints
// (or writes as JSON) success rates, errors and the time split. The Open3D peer runs in
// bench/registration_b1.py on the same pairs (written by adpro-make-pairs).
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/cloud/pcd_io.h"
#include "adpro/registration/registration.h"
#include "pairs/synthetic_pairs.h"

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Benchmark B1 (adpro side): registration of seeded synthetic pairs from real scans"};
  std::string data_dir = ADPRO_SHARED_DATA_DIR;
  std::string json_out;
  int pairs_per_base = 20;
  std::uint64_t seed = 1;
  bool verbose = false, no_refine = false;
  std::vector<std::string> bases = {"milk", "scene_clorox", "scene_mug"};
  adpro::tools::PairOptions pair_options;
  adpro::RegistrationOptions options;
  app.add_option("--data", data_dir, "folder with the real scans")->capture_default_str();
  app.add_option("--pairs", pairs_per_base, "pairs per base cloud")->capture_default_str();
  app.add_option("--seed", seed, "base seed (same numbering as adpro-make-pairs)")->capture_default_str();
  app.add_option("--bases", bases, "base clouds")->capture_default_str();
  app.add_option("--json", json_out, "write per-pair results and the summary here");
  app.add_flag("--verbose", verbose, "one line per pair");
  app.add_flag("--no-refine", no_refine, "FGR only");
  app.add_option("--iterations", options.fgr.iteration_number)->capture_default_str();
  app.add_option("--fgr-min-mu", options.fgr.maximum_correspondence_distance)->capture_default_str();
  app.add_option("--tuples", options.fgr.maximum_tuple_count)->capture_default_str();

  app.add_option("--normal-voxels", options.features.normal_radius_voxels)->capture_default_str();
  app.add_option("--feature-voxels", options.features.feature_radius_voxels)->capture_default_str();
  app.add_option("--max-neighbors", options.features.max_feature_neighbors)->capture_default_str();
  app.add_option("--smoothing-voxels", options.features.smoothing_radius_voxels)->capture_default_str();
  app.add_option("--refine-initial-voxels", options.refinement.initial_correspondence_voxels)->capture_default_str();
  app.add_option("--refine-final-voxels", options.refinement.final_correspondence_voxels)->capture_default_str();
  app.add_option("--refine-loss-voxels", options.refinement.loss_scale_voxels)->capture_default_str();
  app.add_option("--refine-outer", options.refinement.outer_iterations)->capture_default_str();
  app.add_option("--retry-below-fitness", options.retry_below_fitness)->capture_default_str();
  app.add_option("--max-attempts", options.max_attempts)->capture_default_str();
  app.add_option("--retry-min-gain", options.retry_min_gain)->capture_default_str();
  app.add_option("--screen-points", options.screen_points)->capture_default_str();
  app.add_option("--screen-outer", options.screen_outer_iterations)->capture_default_str();
  app.add_option("--hypothesis-distance-voxels", options.hypotheses.distance_tolerance_voxels)->capture_default_str();
  app.add_option("--hypothesis-normal-tolerance", options.hypotheses.normal_tolerance)->capture_default_str();
  app.add_option("--refine-solver-iterations", options.refinement.solver_iterations)->capture_default_str();
  app.add_option("--refine-max-variation", options.refinement.max_plane_surface_variation)->capture_default_str();
  app.add_option("--refine-points", options.refinement.max_points)->capture_default_str();
  bool no_project = false;
  app.add_flag("--refine-raw-points", no_project, "refine on the clouds as given, not on their smoothed points");
  app.add_option("--threads", options.features.threads)->capture_default_str();
  app.add_option("--min-thickness", pair_options.min_crop_thickness)->capture_default_str();
  app.add_option("--min-stability", pair_options.min_crop_stability)->capture_default_str();
  app.add_option("--crop-min", pair_options.crop_radius_min_m)->capture_default_str();
  app.add_option("--crop-max", pair_options.crop_radius_max_m)->capture_default_str();
  app.add_option("--noise-max", pair_options.noise_max_fraction)->capture_default_str();
  app.add_option("--keep-min", pair_options.keep_min_fraction)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  options.refine = !no_refine;
  options.refinement.match_smoothed_points = !no_project;
  options.fgr.threads = options.features.threads;

  adpro::PcdReadOptions read_options;
  read_options.non_finite = adpro::NonFinitePolicy::kDrop;

  nlohmann::json rows = nlohmann::json::array();
  struct Group {
    int pairs = 0, success = 0, refined_ok = 0, errors = 0;
    std::vector<double> rot, trans, sym, total, features, matching, fgr, refine;
  } asym, sym;
  const auto& known = adpro::tools::B1Bases();
  for (std::size_t b = 0; b < known.size(); ++b) {
    const adpro::tools::PairBase& base = known[b];
    const bool wanted = std::find(bases.begin(), bases.end(), base.name) != bases.end();
    if (!wanted) continue;
    const auto cloud = adpro::ReadPcd(data_dir + "/" + base.file, read_options);
    if (!cloud.ok()) {
      std::cerr << cloud.status().message() << "\n";
      return 1;
    }
    for (int i = 0; i < pairs_per_base; ++i) {
      const std::uint64_t pair_seed = adpro::tools::PairSeed(seed, b, pairs_per_base, i);
      const auto pair = adpro::tools::MakePair(cloud->cloud, base, pair_seed, pair_options);
      if (!pair.ok()) {
        std::cerr << pair.status().message() << "\n";
        return 1;
      }
      Group& g = base.symmetric ? sym : asym;
      ++g.pairs;
      adpro::RegistrationOptions o = options;
      o.num_points = 0;  // the pair is already subsampled
      const auto result = adpro::RegisterClouds(pair->source, pair->target, o);
      nlohmann::json row = {{"name", std::string(base.name) + "_" + std::to_string(i)}, {"symmetric", base.symmetric}};
      if (!result.ok()) {
        ++g.errors;
        row["error"] = result.status().ToString();
        if (verbose) std::printf("%-16s error: %s\n", row["name"].get<std::string>().c_str(), result.status().ToString().c_str());
        rows.push_back(row);
        continue;
      }
      const auto e = adpro::tools::EvaluatePair(*pair, result->target_T_source);
      const auto e_fgr = adpro::tools::EvaluatePair(*pair, result->fgr.target_T_source);
      const bool ok = base.symmetric ? e.symmetric_fraction < 0.02 : (e.rotation_deg < 5.0 && e.translation_fraction < 0.02);
      const bool fine = e.rotation_deg < 1.0 && e.translation_fraction < 0.005;
      double gt_fitness = 0.0, gt_rmse = 0.0;
      adpro::ScoreAlignment(pair->source, pair->target, pair->target_T_source, result->inlier_distance_m, &gt_fitness,
                            &gt_rmse);
      g.success += ok;
      g.refined_ok += fine;
      g.rot.push_back(e.rotation_deg);
      g.trans.push_back(100 * e.translation_fraction);
      g.sym.push_back(100 * e.symmetric_fraction);
      g.total.push_back(result->time_ms.total);
      g.features.push_back(result->time_ms.features);
      g.matching.push_back(result->time_ms.matching);
      g.fgr.push_back(result->time_ms.fgr);
      g.refine.push_back(result->time_ms.refine);
      row.update({{"rotation_deg", e.rotation_deg}, {"translation_pct", 100 * e.translation_fraction},
                  {"symmetric_pct", 100 * e.symmetric_fraction}, {"fgr_rotation_deg", e_fgr.rotation_deg},
                  {"fgr_translation_pct", 100 * e_fgr.translation_fraction}, {"success", ok},
                  {"fitness", result->fitness}, {"gt_fitness", gt_fitness},
                  {"attempts", result->attempts}, {"answer_attempt", result->answer_attempt},
                  {"fgr_refined_fitness", result->fgr_refined_fitness}, {"time_ms", result->time_ms.total},
                  {"noise_pct", 100 * pair->noise_sigma_m / pair->diameter_m},
                  {"keep", {pair->source_keep, pair->target_keep}}});
      if (verbose) {
        std::printf("%-16s %s rot %7.3f deg  trans %6.3f%%  sym %6.3f%%  | fgr rot %7.3f trans %6.3f%% | fit %.2f (gt %.2f, fgr %.2f) answer %d/%d  noise %.2f%%  keep %.2f/%.2f  stab %.3f  %.0f ms\n",
                    row["name"].get<std::string>().c_str(), ok ? "ok  " : "FAIL", e.rotation_deg,
                    100 * e.translation_fraction, 100 * e.symmetric_fraction, e_fgr.rotation_deg,
                    100 * e_fgr.translation_fraction, result->fitness, gt_fitness, result->fgr_refined_fitness, result->answer_attempt, result->attempts, 100 * pair->noise_sigma_m / pair->diameter_m,
                    pair->source_keep, pair->target_keep, pair->stability, result->time_ms.total);
      }
      rows.push_back(row);
    }
  }
  nlohmann::json summary;
  for (auto [name, g] : {std::pair<const char*, Group*>{"asymmetric", &asym}, {"symmetric", &sym}}) {
    if (g->pairs == 0) continue;
    summary[name] = {{"pairs", g->pairs}, {"success", g->success}, {"refined_under_1deg_0.5pct", g->refined_ok},
                     {"errors", g->errors}, {"median_rotation_deg", Median(g->rot)},
                     {"median_translation_pct", Median(g->trans)}, {"median_symmetric_pct", Median(g->sym)},
                     {"median_time_ms", {{"total", Median(g->total)}, {"features", Median(g->features)},
                                         {"matching", Median(g->matching)}, {"fgr", Median(g->fgr)},
                                         {"refine", Median(g->refine)}}}};
    std::printf("%-10s success %d/%d  refined<1deg,0.5%% %d/%d  errors %d  median rot %.3f deg trans %.3f%% sym %.3f%%  "
                "time %.1f ms (features %.1f matching %.1f fgr %.1f refine %.1f)\n",
                name, g->success, g->pairs, g->refined_ok, g->pairs, g->errors, Median(g->rot), Median(g->trans),
                Median(g->sym), Median(g->total), Median(g->features), Median(g->matching), Median(g->fgr),
                Median(g->refine));
  }
  if (!json_out.empty()) std::ofstream(json_out) << nlohmann::json{{"summary", summary}, {"pairs", rows}}.dump(1) << "\n";
  return 0;
}
