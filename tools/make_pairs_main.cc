// adpro-make-pairs: writes the seeded synthetic registration pairs of benchmark B1 (from
// the real scans) as PCD files plus a pairs.json with the ground truth, so that adpro and
// Open3D register identical inputs.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/cloud/pcd_io.h"
#include "pairs/synthetic_pairs.h"

namespace {

nlohmann::json MatrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Write seeded synthetic registration pairs (benchmark B1) from the real scans"};
  std::string data_dir = ADPRO_SHARED_DATA_DIR;
  std::string out_dir;
  int per_base = 10;
  std::uint64_t seed = 1;
  adpro::tools::PairOptions options;
  app.add_option("--data", data_dir, "folder with milk.pcd and the scene scans")->capture_default_str();
  app.add_option("--out", out_dir, "output folder (created)")->required();
  app.add_option("--pairs", per_base, "pairs per base cloud")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "base seed")->capture_default_str();
  app.add_option("--points", options.points, "points per cloud")->capture_default_str();
  app.add_option("--noise-max", options.noise_max_fraction, "max noise sigma (fraction of diameter)")
      ->capture_default_str();
  app.add_option("--keep-min", options.keep_min_fraction, "min fraction of the base each view keeps")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::cerr << "adpro-make-pairs: cannot create " << out_dir << ": " << ec.message() << "\n";
    return 1;
  }
  adpro::PcdReadOptions read_options;
  read_options.non_finite = adpro::NonFinitePolicy::kDrop;  // organized scans mark holes with NaN
  nlohmann::json pairs = nlohmann::json::array();
  const auto& bases = adpro::tools::B1Bases();
  for (std::size_t b = 0; b < bases.size(); ++b) {
    const adpro::tools::PairBase& base = bases[b];
    const auto cloud = adpro::ReadPcd(data_dir + "/" + base.file, read_options);
    if (!cloud.ok()) {
      std::cerr << "adpro-make-pairs: " << cloud.status().message() << "\n";
      return 1;
    }
    for (int i = 0; i < per_base; ++i) {
      const std::uint64_t pair_seed = adpro::tools::PairSeed(seed, b, per_base, i);
      const auto pair = adpro::tools::MakePair(cloud->cloud, base, pair_seed, options);
      if (!pair.ok()) {
        std::cerr << "adpro-make-pairs: " << base.name << " pair " << i << ": " << pair.status().message() << "\n";
        return 1;
      }
      const std::string name = std::string(base.name) + "_" + std::to_string(i);
      const std::string source_file = name + "_source.pcd";
      const std::string target_file = name + "_target.pcd";
      for (const auto& [file, c] : {std::pair{source_file, &pair->source}, std::pair{target_file, &pair->target}}) {
        if (auto s = adpro::WritePcd(out_dir + "/" + file, *c); !s.ok()) {
          std::cerr << "adpro-make-pairs: " << s.message() << "\n";
          return 1;
        }
      }
      pairs.push_back({{"name", name},
                       {"base", base.name},
                       {"symmetric", base.symmetric},
                       {"source", source_file},
                       {"target", target_file},
                       {"target_T_source", MatrixJson(pair->target_T_source)},
                       {"diameter_m", pair->diameter_m},
                       {"noise_sigma_m", pair->noise_sigma_m},
                       {"source_keep", pair->source_keep},
                       {"target_keep", pair->target_keep},
                       {"crop_radius_m", pair->crop_radius_m},
                       {"seed", pair_seed}});
    }
  }
  std::ofstream(out_dir + "/pairs.json") << nlohmann::json{{"seed", seed}, {"pairs", pairs}}.dump(1) << "\n";
  std::cout << "wrote " << pairs.size() << " pairs to " << out_dir << "\n";
  return 0;
}
