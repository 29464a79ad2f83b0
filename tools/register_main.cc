// adpro-register SOURCE.pcd TARGET.pcd: registers SOURCE onto TARGET with FPFH + FGR +
// Ceres refinement and prints the 4x4 transform mapping source points onto the target,
// fitness, inlier RMSE and the time split (file loading excluded).
#include <malloc.h>

#include <cstdio>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "adpro/cloud/pcd_io.h"
#include "adpro/logging.h"
#include "adpro/registration/registration.h"

namespace {

nlohmann::json MatrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json ResultJson(const adpro::RegistrationResult& r) {
  nlohmann::json j;
  j["transform"] = MatrixJson(r.target_T_source);
  j["fitness"] = r.fitness;
  j["rmse"] = r.inlier_rmse_m;
  j["inlier_distance_m"] = r.inlier_distance_m;
  j["refined"] = r.refined;
  j["refine_converged"] = r.refine_converged;
  j["source_points"] = r.source_points;
  j["target_points"] = r.target_points;
  j["normal_radius_m"] = r.normal_radius_m;
  j["feature_radius_m"] = r.feature_radius_m;
  j["fgr"] = {{"transform", MatrixJson(r.fgr.target_T_source)},
              {"mutual_matches", r.fgr.mutual_matches},
              {"correspondences", r.fgr.correspondences},
              {"iterations", r.fgr.iterations},
              {"inlier_fraction", r.fgr.inlier_fraction}};
  if (r.refined) {
    j["refine"] = {{"outer_iterations", r.refinement.outer_iterations},
                   {"correspondences", r.refinement.correspondences},
                   {"point_to_plane", r.refinement.point_to_plane},
                   {"converged", r.refinement.converged},
                   {"attempts", r.attempts},
                   {"answer_attempt", r.answer_attempt}};
  }
  j["time_ms"] = {{"features", r.time_ms.features}, {"matching", r.time_ms.matching},
                  {"fgr", r.time_ms.fgr},           {"refine", r.time_ms.refine},
                  {"total", r.time_ms.total}};
  return j;
}

void PrintText(const adpro::RegistrationResult& r) {
  std::printf("transform (maps source onto target):\n");
  for (int row = 0; row < 4; ++row) {
    std::printf("  % .6f % .6f % .6f % .6f\n", r.target_T_source(row, 0), r.target_T_source(row, 1),
                r.target_T_source(row, 2), r.target_T_source(row, 3));
  }
  std::printf("fitness %.4f  rmse %.6f m  (inliers within %.6f m)\n", r.fitness, r.inlier_rmse_m,
              r.inlier_distance_m);
  std::printf("points: source %zu, target %zu; radii: normal %.4f m, feature %.4f m\n", r.source_points,
              r.target_points, r.normal_radius_m, r.feature_radius_m);
  std::printf("fgr: %zu mutual matches, %zu correspondences, %d iterations\n", r.fgr.mutual_matches,
              r.fgr.correspondences, r.fgr.iterations);
  if (r.refined) {
    std::printf("refine: %d outer iterations, %s; answer %d of %d tried (1 = FGR's)\n", r.refinement.outer_iterations,
                r.refinement.converged ? "converged" : "not converged (iteration limit)", r.answer_attempt, r.attempts);
  } else {
    std::printf("refine: off\n");
  }
  std::printf("time_ms: features %.1f  matching %.1f  fgr %.1f  refine %.1f  total %.1f\n", r.time_ms.features,
              r.time_ms.matching, r.time_ms.fgr, r.time_ms.refine, r.time_ms.total);
}

}  // namespace

int main(int argc, char** argv) {
#ifdef __GLIBC__
  // One registration per process: memory freed by one stage is reused by the next instead
  // of being unmapped and faulted in again (each refinement's Ceres solve allocates a
  // Jacobian of every correspondence, above glibc's initial 128 KiB mapping threshold for
  // clouds of a few thousand points). glibc raises both thresholds on its own once it frees
  // a large mapped block, which the per-pass threads exiting used to do early by chance;
  // the kept helper threads never exit (docs/registration.md, "eleventh session").
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
#endif
  CLI::App app{"Register SOURCE onto TARGET (FPFH + Fast Global Registration + Ceres refinement)"};
  std::string source_path, target_path, log_level = "warn";
  adpro::RegistrationOptions options;
  bool no_refine = false, as_json = false, drop_non_finite = false;
  app.add_option("SOURCE", source_path, "PCD file of the cloud to move")->required();
  app.add_option("TARGET", target_path, "PCD file of the fixed cloud")->required();
  app.add_option("--points", options.num_points, "random points kept per cloud (0 = all)")
      ->capture_default_str();
  app.add_option("--voxel", options.voxel_size_m, "voxel grid size in meters before subsampling (0 = off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--iterations", options.fgr.iteration_number, "FGR Gauss-Newton iterations")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--normal-radius", options.features.normal_radius_m, "normal radius in meters (0 = derived)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--feature-radius", options.features.feature_radius_m, "FPFH radius in meters (0 = derived)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--threads", options.features.threads, "worker threads (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--no-refine", no_refine, "skip the Ceres refinement (FGR only)");
  app.add_option("--seed", options.seed, "seed of the subsampling and the tuple test")->capture_default_str();
  app.add_flag("--drop-non-finite", drop_non_finite,
               "drop NaN/Inf points (holes of organized scans) instead of refusing the file");
  app.add_flag("--json", as_json, "print one JSON object on stdout");
  app.add_option("--log-level", log_level, adpro::LogLevelNames())->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (adpro::Status s = adpro::SetLogLevel(log_level); !s.ok()) {
    std::cerr << "adpro-register: " << s.message() << "\n";
    return 2;
  }
  options.refine = !no_refine;
  options.fgr.threads = options.features.threads;
  options.refinement.threads = options.features.threads;
  options.fgr.seed = options.seed;

  adpro::PcdReadOptions read_options;
  if (drop_non_finite) read_options.non_finite = adpro::NonFinitePolicy::kDrop;
  const auto source = adpro::ReadPcd(source_path, read_options);
  if (!source.ok()) {
    std::cerr << "adpro-register: SOURCE: " << source.status().message() << "\n";
    return 1;
  }
  const auto target = adpro::ReadPcd(target_path, read_options);
  if (!target.ok()) {
    std::cerr << "adpro-register: TARGET: " << target.status().message() << "\n";
    return 1;
  }
  spdlog::info("source {} points ({} non-finite dropped), target {} points ({} dropped)", source->cloud.size(),
               source->dropped_non_finite, target->cloud.size(), target->dropped_non_finite);

  const auto result = adpro::RegisterClouds(source->cloud, target->cloud, options);
  if (!result.ok()) {
    std::cerr << "adpro-register: " << result.status().ToString() << "\n";
    return 1;
  }
  if (as_json) {
    std::cout << ResultJson(*result).dump() << "\n";
  } else {
    PrintText(*result);
  }
  return 0;
}
