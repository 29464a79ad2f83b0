#include "adpro/registration/compatible_hypotheses.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include "adpro/cloud/kdtree.h"
#include "adpro/cloud/subsample.h"
#include "adpro/geometry/rotation.h"
#include "adpro/random.h"
#include "alignment_score.h"
#include "parallel_for.h"

namespace adpro {
namespace {

constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;

// Rows of a symmetric boolean matrix as 64-bit words.
class BitMatrix {
 public:
  explicit BitMatrix(std::size_t n) : n_(n), words_((n + 63) / 64), bits_(n * words_, 0) {}
  void Set(std::size_t i, std::size_t j) { bits_[i * words_ + j / 64] |= std::uint64_t{1} << (j % 64); }
  bool Get(std::size_t i, std::size_t j) const { return (bits_[i * words_ + j / 64] >> (j % 64)) & 1u; }
  std::size_t RowCount(std::size_t i) const {
    std::size_t c = 0;
    for (std::size_t w = 0; w < words_; ++w) c += static_cast<std::size_t>(__builtin_popcountll(bits_[i * words_ + w]));
    return c;
  }
  // Number of k compatible with both i and j.
  std::size_t CommonCount(std::size_t i, std::size_t j) const {
    std::size_t c = 0;
    const std::uint64_t* a = bits_.data() + i * words_;
    const std::uint64_t* b = bits_.data() + j * words_;
    for (std::size_t w = 0; w < words_; ++w) c += static_cast<std::size_t>(__builtin_popcountll(a[w] & b[w]));
    return c;
  }
  std::size_t size() const { return n_; }

 private:
  std::size_t n_, words_;
  std::vector<std::uint64_t> bits_;
};

Eigen::Matrix4d FitRigid(const CloudFeatures& source, const CloudFeatures& target,
                         const std::vector<Correspondence>& matches, const std::vector<std::uint32_t>& members) {
  Eigen::Matrix3Xd s(3, static_cast<Eigen::Index>(members.size()));
  Eigen::Matrix3Xd t(3, static_cast<Eigen::Index>(members.size()));
  for (std::size_t k = 0; k < members.size(); ++k) {
    const Correspondence& c = matches[members[k]];
    s.col(static_cast<Eigen::Index>(k)) = source.cloud.points[c.source].cast<double>();
    t.col(static_cast<Eigen::Index>(k)) = target.cloud.points[c.target].cast<double>();
  }
  return Eigen::umeyama(s, t, /*with_scaling=*/false);
}

std::vector<std::uint32_t> Agreeing(const CloudFeatures& source, const CloudFeatures& target,
                                    const std::vector<Correspondence>& matches, const Eigen::Matrix4d& pose,
                                    float inlier2) {
  const Eigen::Matrix3f r = pose.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = pose.topRightCorner<3, 1>().cast<float>();
  std::vector<std::uint32_t> out;
  for (std::size_t k = 0; k < matches.size(); ++k) {
    const Correspondence& c = matches[k];
    if ((r * source.cloud.points[c.source] + t - target.cloud.points[c.target]).squaredNorm() < inlier2) {
      out.push_back(static_cast<std::uint32_t>(k));
    }
  }
  return out;
}


}  // namespace

Status CompatibleHypothesesOptions::Validate() const {
  const auto positive = [](double v, const char* name) {
    return v > 0.0 && std::isfinite(v) ? Status::Ok()
                                       : InvalidArgument(std::string("hypotheses: ") + name + " must be > 0");
  };
  for (const Status& s : {positive(distance_tolerance_voxels, "distance_tolerance_voxels"),
                          positive(normal_tolerance, "normal_tolerance"), positive(inlier_voxels, "inlier_voxels"),
                          positive(distinct_rotation_deg, "distinct_rotation_deg")}) {
    if (!s.ok()) return s;
  }
  if (!(min_pair_distance_voxels >= 0.0)) return InvalidArgument("hypotheses: min_pair_distance_voxels must be >= 0");
  if (max_matches < 3) return InvalidArgument("hypotheses: max_matches must be >= 3");
  if (seeds < 1) return InvalidArgument("hypotheses: seeds must be >= 1");
  if (consensus_size < 2) return InvalidArgument("hypotheses: consensus_size must be >= 2");
  if (threads < 0) return InvalidArgument("hypotheses: threads must be >= 0 (0 = all)");
  if (max_hypotheses < 1) return InvalidArgument("hypotheses: max_hypotheses must be >= 1");
  return Status::Ok();
}

std::vector<AlignmentHypothesis> CompatibleHypotheses(const CloudFeatures& source, const CloudFeatures& target,
                                                      const std::vector<Correspondence>& all_matches,
                                                      const CompatibleHypothesesOptions& options,
                                                      const Eigen::Matrix4d* known_answer,
                                                      const PointKdTree* target_tree) {
  std::vector<AlignmentHypothesis> out;
  if (!options.Validate().ok() || all_matches.size() < 3) return out;
  for (const Correspondence& c : all_matches) {
    if (c.source >= source.size() || c.target >= target.size()) return out;  // not matches of these clouds
  }
  const double voxel = target.scale.voxel_equivalent_m();
  // The quadratic test runs on a seeded subset; agreement is counted on all matches.
  std::vector<Correspondence> matches = all_matches;
  if (matches.size() > options.max_matches) {
    std::mt19937_64 rng(options.seed);
    for (std::size_t k = 0; k < options.max_matches; ++k) {
      std::swap(matches[k], matches[k + UniformIndex(rng, matches.size() - k)]);
    }
    matches.resize(options.max_matches);
  }
  const std::size_t n = matches.size();
  const float tolerance = static_cast<float>(options.distance_tolerance_voxels * voxel);
  const float min_distance = static_cast<float>(options.min_pair_distance_voxels * voxel);
  const float normal_tolerance = static_cast<float>(options.normal_tolerance);
  BitMatrix compatible(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& si = source.cloud.points[matches[i].source];
    const Eigen::Vector3f& ti = target.cloud.points[matches[i].target];
    const Eigen::Vector3f& nsi = source.normals[matches[i].source];
    const Eigen::Vector3f& nti = target.normals[matches[i].target];
    for (std::size_t j = i + 1; j < n; ++j) {
      const Eigen::Vector3f ds = source.cloud.points[matches[j].source] - si;
      const Eigen::Vector3f dt = target.cloud.points[matches[j].target] - ti;
      const float ls = ds.norm(), lt = dt.norm();
      if (std::abs(ls - lt) >= tolerance || ls < min_distance || lt < min_distance) continue;
      // Normals' signs may differ between two views: compare absolute cosines.
      const Eigen::Vector3f& nsj = source.normals[matches[j].source];
      const Eigen::Vector3f& ntj = target.normals[matches[j].target];
      if (std::abs(std::abs(nsi.dot(nsj)) - std::abs(nti.dot(ntj))) >= normal_tolerance) continue;
      if (std::abs(std::abs(nsi.dot(ds)) / ls - std::abs(nti.dot(dt)) / lt) >= normal_tolerance) continue;
      if (std::abs(std::abs(nsj.dot(ds)) / ls - std::abs(ntj.dot(dt)) / lt) >= normal_tolerance) continue;
      compatible.Set(i, j);
      compatible.Set(j, i);
    }
  }

  std::vector<std::size_t> degree(n);
  for (std::size_t i = 0; i < n; ++i) degree[i] = compatible.RowCount(i);
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return degree[a] > degree[b]; });

  const float inlier2 = static_cast<float>(std::pow(options.inlier_voxels * voxel, 2));
  std::vector<AlignmentHypothesis> candidates;
  std::vector<std::pair<std::size_t, std::uint32_t>> partners;
  // A seed that an earlier hypothesis already explains would mostly grow the same group
  // again: skip it, so that one dominant group cannot take every seed.
  std::vector<std::uint8_t> explained(n, 0);
  for (std::size_t s = 0; s < n && candidates.size() < static_cast<std::size_t>(options.seeds); ++s) {
    const std::uint32_t i = order[s];
    if (degree[i] < 2) break;
    if (explained[i]) continue;
    partners.clear();
    for (std::uint32_t j = 0; j < n; ++j) {
      if (compatible.Get(i, j)) partners.emplace_back(compatible.CommonCount(i, j), j);
    }
    const std::size_t keep = std::min(partners.size(), static_cast<std::size_t>(options.consensus_size));
    std::partial_sort(partners.begin(), partners.begin() + static_cast<std::ptrdiff_t>(keep), partners.end(),
                      [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<std::uint32_t> members = {i};
    for (std::size_t k = 0; k < keep; ++k) members.push_back(partners[k].second);
    if (members.size() < 3) continue;
    Eigen::Matrix4d pose = FitRigid(source, target, matches, members);
    if (!pose.allFinite()) continue;
    // Refit on every match that agrees (all matches, not only the subset), then twice on
    // those within half the distance: chance agreements inside the wider radius would tilt it.
    for (const float radius2 : {inlier2, inlier2 / 4.f, inlier2 / 4.f}) {
      const std::vector<std::uint32_t> fit_on = Agreeing(source, target, all_matches, pose, radius2);
      if (fit_on.size() < 3) break;
      const Eigen::Matrix4d refit = FitRigid(source, target, all_matches, fit_on);
      if (!refit.allFinite()) break;
      pose = refit;
    }
    const std::vector<std::uint32_t> agreeing = Agreeing(source, target, all_matches, pose, inlier2);
    candidates.push_back({pose, agreeing.size(), 0.0});
    explained[i] = 1;
    // Indices into the subset: the same as into all matches unless it was subsampled.
    const bool subsampled = matches.size() < all_matches.size();
    for (std::uint32_t k : subsampled ? Agreeing(source, target, matches, pose, inlier2) : agreeing) explained[k] = 1;
  }
  // Rank by how much of the source each answer puts on the target, not by its support
  // among the matches: the wrong group FGR took is usually the best supported one, while
  // the truth fits the clouds better (B1's flipped pairs: fitness 0.3-0.5 against 0.6-0.8).
  if (options.score_points > 0 && !candidates.empty()) {
    std::unique_ptr<PointKdTree> own_tree;
    if (target_tree == nullptr) {
      own_tree = std::make_unique<PointKdTree>(target.cloud);
      target_tree = own_tree.get();
    }
    const PointCloud probe = RandomSubsample(source.cloud, options.score_points, options.seed);
    const double inlier = options.inlier_voxels * voxel;
    internal::ParallelFor(candidates.size(), internal::ResolveThreadCount(options.threads), [&](std::size_t begin, std::size_t end) {
      for (std::size_t k = begin; k < end; ++k) {
        double rmse = 0.0;
        internal::ScoreWithTree(probe, *target_tree, candidates[k].target_T_source, inlier,
                                &candidates[k].coarse_fitness, &rmse);
      }
    }, /*block=*/4);
  }
  std::stable_sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) {
    return a.coarse_fitness != b.coarse_fitness ? a.coarse_fitness > b.coarse_fitness
                                                : a.agreeing_matches > b.agreeing_matches;
  });
  const double distinct_rad = options.distinct_rotation_deg * kRadiansPerDegree;
  const auto near = [distinct_rad](const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
    return RotationAngleBetween(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()) < distinct_rad;
  };
  for (const AlignmentHypothesis& h : candidates) {
    if (known_answer != nullptr && near(h.target_T_source, *known_answer)) continue;
    bool distinct = true;
    for (const AlignmentHypothesis& kept : out) {
      if (near(h.target_T_source, kept.target_T_source)) {
        distinct = false;
        break;
      }
    }
    if (!distinct) continue;
    out.push_back(h);
    if (out.size() >= static_cast<std::size_t>(options.max_hypotheses)) break;
  }
  return out;
}

}  // namespace adpro
