// Seeded synthetic registration pairs made from real scans (BENCHMARKS.md B1): a base
// cloud (a whole object, or a spherical crop of a scene scan), two independently cropped
// views of it (partial overlap), each an independent random subset of `points` points with
// its own Gaussian noise, the second moved by a uniform random rotation and a random
// translation. Ground truth: target_T_source.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"
#include "adpro/status.h"

namespace adpro::tools {

struct PairOptions {
  std::size_t points = 4096;               // per cloud
  double noise_min_fraction = 0.0025;      // noise sigma as a fraction of the base diameter
  double noise_max_fraction = 0.01;
  double keep_min_fraction = 0.6;          // each view keeps this much of the base (partial overlap)
  double keep_max_fraction = 1.0;
  double max_translation_fraction = 1.0;   // translation up to this times the diameter
  // Scene crops: radius range, and the checks that make a crop a usable asymmetric shape.
  double crop_radius_min_m = 0.12;
  double crop_radius_max_m = 0.25;
  std::size_t min_crop_points = 6000;
  // sqrt(lambda_min / lambda_max) of the crop's covariance: rejects bare planes.
  double min_crop_thickness = 0.15;
  // Geometric stability of the crop for registration (Gelfand et al. 2003): the smallest
  // over the largest eigenvalue of the point-to-plane 6x6 matrix sum [p x n; n][p x n; n]^T
  // (p centred and scaled to unit radius). Near 0 the crop can slide or spin without
  // changing its surface (a plane, a cylinder, a table with a flat box): such a crop has no
  // unique registration and is not an "asymmetric shape". 0 disables the check.
  double min_crop_stability = 0.02;
  int max_crop_attempts = 200;
};

struct SyntheticPair {
  PointCloud source;
  PointCloud target;
  Eigen::Matrix4d target_T_source = Eigen::Matrix4d::Identity();
  double diameter_m = 0.0;      // bounding-box diagonal of the base cloud
  double noise_sigma_m = 0.0;
  double source_keep = 1.0;
  double target_keep = 1.0;
  Eigen::Vector3d crop_center = Eigen::Vector3d::Zero();
  double crop_radius_m = 0.0;   // 0 for whole objects
  double stability = 0.0;       // RegistrationStability of the base
};

// The stability measure above, of `cloud` (subsampled to 4096 points inside).
double RegistrationStability(const PointCloud& cloud);

// Whole-object pair from `base`.
StatusOr<SyntheticPair> MakeObjectPair(const PointCloud& base, std::uint64_t seed, const PairOptions& options);

// Pair from a random spherical crop of `scene` that passes the size and thickness checks;
// kFailedPrecondition when none is found in max_crop_attempts.
StatusOr<SyntheticPair> MakeSceneCropPair(const PointCloud& scene, std::uint64_t seed, const PairOptions& options);

// The base clouds of benchmark B1, in the order their pairs are numbered: file names in
// ../shared/data/real.
struct PairBase {
  const char* name;
  const char* file;
  bool crop;       // spherical crops of a scene scan; false = the whole object
  bool symmetric;  // scored by the symmetry-aware error
};
const std::vector<PairBase>& B1Bases();

// The seed of pair `index` of base number `base_index` in a run seeded `seed`, so that
// adpro-make-pairs and adpro-bench-registration produce the same pairs.
std::uint64_t PairSeed(std::uint64_t seed, std::size_t base_index, int pairs_per_base, int index);

// MakeSceneCropPair or MakeObjectPair, as `base` says.
StatusOr<SyntheticPair> MakePair(const PointCloud& cloud, const PairBase& base, std::uint64_t seed,
                                 const PairOptions& options);

// Uniform random rotation (normalized 4-D Gaussian quaternion).
Eigen::Matrix3d RandomRotation(std::uint64_t seed);

// Errors of an estimate against the ground truth.
struct PairError {
  double rotation_deg = 0.0;
  double translation_fraction = 0.0;  // |T_est c - T_gt c| / diameter, c = source centroid
  // Symmetry-aware: mean distance from each estimated source point to the nearest
  // ground-truth-placed source point, as a fraction of the diameter.
  double symmetric_fraction = 0.0;
};
PairError EvaluatePair(const SyntheticPair& pair, const Eigen::Matrix4d& estimate);

}  // namespace adpro::tools
