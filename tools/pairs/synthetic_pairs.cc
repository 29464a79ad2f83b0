#include "synthetic_pairs.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "adpro/cloud/subsample.h"
#include "adpro/geometry/rotation.h"
#include "adpro/random.h"
#include "adpro/registration/features.h"

namespace adpro::tools {
namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * UniformUnit(rng); }

Eigen::Vector3d RandomDirection(std::mt19937_64& rng) {
  Eigen::Vector3d d(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng));
  return d.normalized();
}

// Keeps the fraction `keep` of `cloud` lying lowest along a random direction: a planar cut,
// as a view that sees only part of the object.
PointCloud CutView(const PointCloud& cloud, double keep, std::mt19937_64& rng) {
  if (keep >= 1.0) return cloud;
  const Eigen::Vector3f d = RandomDirection(rng).cast<float>();
  std::vector<float> proj(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) proj[i] = d.dot(cloud.points[i]);
  std::vector<float> sorted = proj;
  const std::size_t k = std::min(sorted.size() - 1, static_cast<std::size_t>(keep * static_cast<double>(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
  const float limit = sorted[k];
  PointCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (proj[i] <= limit) out.points.push_back(cloud.points[i]);
  }
  return out;
}

PointCloud Noisy(const PointCloud& cloud, double sigma, std::mt19937_64& rng) {
  PointCloud out = cloud;
  for (auto& p : out.points) {
    p += (sigma * Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng))).cast<float>();
  }
  return out;
}

double Thickness(const PointCloud& cloud) {
  const Eigen::Vector3d l = PrincipalVariances(cloud);
  return l[2] > 0.0 ? std::sqrt(l[0] / l[2]) : 0.0;
}

SyntheticPair MakeFromBase(const PointCloud& base, std::mt19937_64& rng, const PairOptions& options) {
  SyntheticPair pair;
  pair.diameter_m = BoundingBoxDiagonal(base);
  pair.noise_sigma_m = pair.diameter_m * Uniform(rng, options.noise_min_fraction, options.noise_max_fraction);
  pair.source_keep = Uniform(rng, options.keep_min_fraction, options.keep_max_fraction);
  pair.target_keep = Uniform(rng, options.keep_min_fraction, options.keep_max_fraction);

  const PointCloud source_view = CutView(base, pair.source_keep, rng);
  const PointCloud target_view = CutView(base, pair.target_keep, rng);
  pair.source = Noisy(RandomSubsample(source_view, options.points, rng()), pair.noise_sigma_m, rng);
  PointCloud target = Noisy(RandomSubsample(target_view, options.points, rng()), pair.noise_sigma_m, rng);

  const Eigen::Matrix3d rotation = RandomRotation(rng());
  const Eigen::Vector3d translation =
      RandomDirection(rng) * Uniform(rng, 0.0, options.max_translation_fraction * pair.diameter_m);
  // The target is the base moved by T about the base's centroid, so the motion does not
  // also carry the crop far from the origin: target = R (p - c) + c + t.
  const Eigen::Vector3d c = Centroid(base);
  pair.target_T_source.topLeftCorner<3, 3>() = rotation;
  pair.target_T_source.topRightCorner<3, 1>() = c + translation - rotation * c;
  for (auto& p : target.points) {
    p = (rotation * p.cast<double>() + Eigen::Vector3d(pair.target_T_source.topRightCorner<3, 1>())).cast<float>();
  }
  pair.target = std::move(target);
  return pair;
}

}  // namespace

double RegistrationStability(const PointCloud& cloud) {
  const PointCloud sample = RandomSubsample(cloud, 4096, 7);
  auto features = ComputeFeatures(sample, FeatureOptions{});
  if (!features.ok()) return 0.0;
  const Eigen::Vector3d c = Centroid(sample);
  double radius = 0.0;
  for (const auto& p : sample.points) radius = std::max(radius, (p.cast<double>() - c).norm());
  if (!(radius > 0.0)) return 0.0;
  Eigen::Matrix<double, 6, 6> m = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t i = 0; i < sample.size(); ++i) {
    if (!features->valid[i]) continue;
    const Eigen::Vector3d p = (sample.points[i].cast<double>() - c) / radius;
    const Eigen::Vector3d n = features->normals[i].cast<double>();
    Eigen::Matrix<double, 6, 1> row;
    row << p.cross(n), n;
    m += row * row.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(m, Eigen::EigenvaluesOnly);
  const auto l = eig.eigenvalues();
  return l[5] > 0.0 ? std::max(0.0, l[0]) / l[5] : 0.0;
}

Eigen::Matrix3d RandomRotation(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Eigen::Quaterniond q(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng), StandardNormal(rng));
  return q.normalized().toRotationMatrix();
}

StatusOr<SyntheticPair> MakeObjectPair(const PointCloud& base, std::uint64_t seed, const PairOptions& options) {
  if (base.size() < 100) return InvalidArgument("object cloud needs at least 100 points");
  std::mt19937_64 rng(seed);
  return MakeFromBase(base, rng, options);
}

StatusOr<SyntheticPair> MakeSceneCropPair(const PointCloud& scene, std::uint64_t seed, const PairOptions& options) {
  if (scene.size() < options.min_crop_points) return InvalidArgument("scene cloud is smaller than min_crop_points");
  std::mt19937_64 rng(seed);
  for (int attempt = 0; attempt < options.max_crop_attempts; ++attempt) {
    const Eigen::Vector3f center = scene.points[UniformIndex(rng, scene.size())];
    const double radius = Uniform(rng, options.crop_radius_min_m, options.crop_radius_max_m);
    const float r2 = static_cast<float>(radius * radius);
    PointCloud crop;
    for (const auto& p : scene.points) {
      if ((p - center).squaredNorm() <= r2) crop.points.push_back(p);
    }
    if (crop.size() < options.min_crop_points || Thickness(crop) < options.min_crop_thickness) continue;
    const double stability = options.min_crop_stability > 0.0 ? RegistrationStability(crop) : 0.0;
    if (stability < options.min_crop_stability) continue;
    SyntheticPair pair = MakeFromBase(crop, rng, options);
    pair.stability = stability;
    pair.crop_center = center.cast<double>();
    pair.crop_radius_m = radius;
    return pair;
  }
  return FailedPrecondition("no crop of the scene passed the size and thickness checks");
}

const std::vector<PairBase>& B1Bases() {
  static const std::vector<PairBase> bases = {
      {"milk", "milk.pcd", false, true},
      {"scene_clorox", "milk_cartoon_all_small_clorox.pcd", true, false},
      {"scene_mug", "table_scene_mug_stereo_textured.pcd", true, false},
  };
  return bases;
}

std::uint64_t PairSeed(std::uint64_t seed, std::size_t base_index, int pairs_per_base, int index) {
  return seed * 1000003ull + base_index * static_cast<std::uint64_t>(pairs_per_base) +
         static_cast<std::uint64_t>(index) + 1;
}

StatusOr<SyntheticPair> MakePair(const PointCloud& cloud, const PairBase& base, std::uint64_t seed,
                                 const PairOptions& options) {
  return base.crop ? MakeSceneCropPair(cloud, seed, options) : MakeObjectPair(cloud, seed, options);
}

PairError EvaluatePair(const SyntheticPair& pair, const Eigen::Matrix4d& estimate) {
  PairError e;
  const Eigen::Matrix3d r_gt = pair.target_T_source.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_est = estimate.topLeftCorner<3, 3>();
  e.rotation_deg = RotationAngleBetween(r_gt, r_est) * 180.0 / M_PI;
  // Translation error where it matters: the displacement of the source's centroid. (The
  // raw translation column mixes in rotation error times the distance to the origin.)
  const Eigen::Vector3d c = Centroid(pair.source);
  const Eigen::Vector3d at_gt = r_gt * c + pair.target_T_source.topRightCorner<3, 1>();
  const Eigen::Vector3d at_est = r_est * c + estimate.topRightCorner<3, 1>();
  e.translation_fraction = (at_est - at_gt).norm() / pair.diameter_m;
  // Brute force is fine here: evaluation only, at most a few thousand points.
  std::vector<Eigen::Vector3d> gt_points, est_points;
  for (const auto& p : pair.source.points) {
    gt_points.push_back(r_gt * p.cast<double>() + pair.target_T_source.topRightCorner<3, 1>());
    est_points.push_back(r_est * p.cast<double>() + estimate.topRightCorner<3, 1>());
  }
  double sum = 0.0;
  for (const auto& q : est_points) {
    double best = INFINITY;
    for (const auto& g : gt_points) best = std::min(best, (q - g).squaredNorm());
    sum += std::sqrt(best);
  }
  e.symmetric_fraction = est_points.empty() ? 0.0 : sum / static_cast<double>(est_points.size()) / pair.diameter_m;
  return e;
}

}  // namespace adpro::tools
