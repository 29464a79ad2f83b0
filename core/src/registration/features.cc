#include "adpro/registration/features.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <queue>
#include <string>

#include <Eigen/Eigenvalues>
#include <spdlog/spdlog.h>

#include "elapsed_ms.h"
#include "kept_scratch.h"
#include "local_surface.h"
#include "nearest_selection.h"
#include "pair_features.h"
#include "parallel_for.h"
#include "radius_grid.h"

namespace adpro {
namespace {

constexpr int kBins = internal::kSpfhBins;
constexpr std::size_t kMstNeighbors = 10;
// A quadric has 6 coefficients; fewer neighbours than this fit noise.
constexpr std::size_t kQuadricMinNeighbors = 12;

// Slots for one call. Up to kKeptScratchBytes they come from a buffer that the calling
// thread keeps between calls and only grows (on huge pages: kept_scratch.h), so a server
// worker reaches its working set on its first requests and then allocates, frees and faults
// in nothing here: the neighbour lists of a 4096-point cloud are 3.3 MB, and freed after
// every cloud they went back to the kernel (malloc_trim) and were faulted in again, RSS
// moving by their size with the registrations in flight. Larger calls (a configuration that
// keeps every point of a big cloud) get their own slots, freed on return, so no thread holds
// more than the bound (rounded up to whole 2 MiB pages).
constexpr std::size_t kKeptScratchBytes = std::size_t{4} << 20;

template <typename T>
using ScratchSlots = internal::ScratchArray<T, kKeptScratchBytes>;

// Every point's neighbour list in one flat buffer of n x capacity slots: one allocation
// instead of one growing vector per point (which, from two threads, made malloc the
// bottleneck of the search pass). The slots are ScratchSlots: a slot is read only after
// Set wrote it.
class NeighborLists {
 public:
  struct Range {
    const Neighbor* first;
    const Neighbor* last;
    const Neighbor* begin() const { return first; }
    const Neighbor* end() const { return last; }
  };
  NeighborLists(std::size_t n, std::size_t capacity, internal::KeptScratch<unsigned char>* kept)
      : capacity_(capacity), slots_(kept, n * capacity), count_(n, 0) {}
  Range Of(std::size_t i) const {
    const Neighbor* first = slots_.data() + i * capacity_;
    return {first, first + count_[i]};
  }
  void Set(std::size_t i, const std::vector<Neighbor>& found) {
    const std::size_t k = std::min(found.size(), capacity_);
    std::copy(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(k), slots_.data() + i * capacity_);
    count_[i] = static_cast<std::uint32_t>(k);
  }

 private:
  std::size_t capacity_;
  ScratchSlots<Neighbor> slots_;
  std::vector<std::uint32_t> count_;
};
// The kMstNeighbors nearest valid neighbours of every valid point inside the normal
// radius (fewer where it has fewer), kMstNeighbors slots per point: the MST's edges. Each
// point's list depends only on its own neighbour list, so the lists are found in parallel
// and the serial tree growth below only reads them.
class MstEdges {
 public:
  MstEdges(const NeighborLists& neighbors, std::size_t n, float normal_r2, const std::vector<std::uint8_t>& valid,
           int threads)
      : to_(n * kMstNeighbors), count_(n, 0) {
    internal::ParallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
      std::vector<Neighbor> near;
      for (std::size_t i = begin; i < end; ++i) {
        if (!valid[i]) continue;
        near.clear();
        for (const auto& nb : neighbors.Of(i)) {
          if (nb.squared_distance <= normal_r2 && nb.index != i && valid[nb.index]) near.push_back(nb);
        }
        internal::KeepNearest(&near, kMstNeighbors);
        for (std::size_t k = 0; k < near.size(); ++k) to_[i * kMstNeighbors + k] = near[k].index;
        count_[i] = static_cast<std::uint8_t>(near.size());
      }
    });
  }
  const std::uint32_t* begin(std::size_t i) const { return to_.data() + i * kMstNeighbors; }
  const std::uint32_t* end(std::size_t i) const { return begin(i) + count_[i]; }

 private:
  std::vector<std::uint32_t> to_;
  std::vector<std::uint8_t> count_;
};

// Orients normals consistently along the surface, then per connected piece outward from
// the cloud's centroid (Hoppe et al. 1992). A per-point rule such as "away from the
// centroid" flips arbitrarily wherever the normal is nearly perpendicular to p - c; those
// flips differ between two partial views of one surface; propagating along a minimum
// spanning tree of 1 - |n_i . n_j| carries each sign from where it is certain.
// Everything here is invariant under rigid motion, so two views of a surface agree.
void OrientNormalsConsistently(const PointCloud& cloud, const Eigen::Vector3f& centroid, const MstEdges& edges,
                               const std::vector<std::uint8_t>& valid, std::vector<Eigen::Vector3f>* normals) {
  const std::size_t n = cloud.size();
  std::vector<std::uint8_t> visited(n, 0);
  std::vector<std::uint32_t> component;
  struct Edge {
    float weight;
    std::uint32_t from, to;
    bool operator>(const Edge& o) const { return weight > o.weight; }
  };
  std::priority_queue<Edge, std::vector<Edge>, std::greater<Edge>> queue;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (!valid[seed] || visited[seed]) continue;
    // Prim's algorithm from `seed` over each point's nearest neighbours (MstEdges): enough
    // to connect the surface, and a fraction of the queue traffic of all of them.
    component.clear();
    visited[seed] = 1;
    component.push_back(static_cast<std::uint32_t>(seed));
    const auto push_edges = [&](std::uint32_t i) {
      for (const std::uint32_t* to = edges.begin(i); to != edges.end(i); ++to) {
        if (visited[*to]) continue;
        queue.push({1.f - std::abs((*normals)[i].dot((*normals)[*to])), i, *to});
      }
    };
    push_edges(static_cast<std::uint32_t>(seed));
    while (!queue.empty()) {
      const Edge e = queue.top();
      queue.pop();
      if (visited[e.to]) continue;
      visited[e.to] = 1;
      if ((*normals)[e.from].dot((*normals)[e.to]) < 0.f) (*normals)[e.to] = -(*normals)[e.to];
      component.push_back(e.to);
      push_edges(e.to);
    }
    // One sign for the whole piece: outward from the centroid on balance.
    double vote = 0.0;
    for (std::uint32_t i : component) vote += static_cast<double>((*normals)[i].dot(cloud.points[i] - centroid));
    if (vote < 0.0) {
      for (std::uint32_t i : component) (*normals)[i] = -(*normals)[i];
    }
  }
}

// Moves point i onto the surface fitted to its neighbours within sqrt(radius2): a
// quadric height field z = h(x, y) over their PCA plane (moving least squares of degree 2),
// or the plane itself when there are too few neighbours for the quadric. The quadric
// matters on curved parts: a plane through the neighbours' centroid sits inside the
// curve, by more where the sampling is sparse.
void SmoothOntoLocalSurface(const PointCloud& cloud, std::size_t i, float radius2, const std::vector<Neighbor>& found,
                            Eigen::Vector3f* smoothed) {
  thread_local internal::LocalOffsets local;
  internal::GatherLocalOffsets(cloud, i, found.data(), found.data() + found.size(), radius2, &local);
  const int count = local.count();
  if (count < 3) return;
  const internal::OffsetMoments moments = internal::SumOffsetMoments(local);
  const Eigen::Vector3d mean = moments.sum / static_cast<double>(count);
  const Eigen::Matrix3d cov = moments.second / static_cast<double>(count) - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  const Eigen::Matrix3d frame = eig.eigenvectors();  // columns: normal, then the two tangents
  if (!frame.allFinite()) return;
  const Eigen::Vector3d n = frame.col(0);
  // The point itself is the origin: in the frame centred at `mean` it is at -mean.
  const Eigen::Vector3d p = frame.transpose() * -mean;
  double height = 0.0;  // h at the point's (x, y); the plane alone gives 0
  if (count >= static_cast<int>(kQuadricMinNeighbors)) {
    // Least squares for z = c . (1, x, y, x^2, xy, y^2) in the tangent frame, through its
    // normal equations.
    const internal::QuadricNormalEquations equations = internal::SumQuadricNormalEquations(local, frame, mean);
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(equations.normal_matrix);
    if (ldlt.info() == Eigen::Success) {
      const Eigen::Matrix<double, 6, 1> c = ldlt.solve(equations.moment);
      Eigen::Matrix<double, 6, 1> at;
      at << 1.0, p.y(), p.z(), p.y() * p.y(), p.y() * p.z(), p.z() * p.z();
      const double h = c.dot(at);
      if (std::isfinite(h)) height = h;
    }
  }
  *smoothed = cloud.points[i] + ((height - p.x()) * n).cast<float>();
}

}  // namespace

Status FeatureOptions::Validate() const {
  if (!(normal_radius_m >= 0.0) || !(feature_radius_m >= 0.0)) {
    return InvalidArgument("features: radii must be >= 0 (0 = derived from the cloud's scale)");
  }
  if (!(normal_radius_voxels > 0.0) || !(feature_radius_voxels > 0.0)) {
    return InvalidArgument("features: radius factors must be > 0");
  }
  if (max_feature_neighbors < 3) {
    return InvalidArgument("features: max_feature_neighbors must be >= 3");
  }
  if (!(smoothing_radius_voxels > 0.0) || !(smoothing_radius_m >= 0.0)) {
    return InvalidArgument("features: smoothing_radius_voxels must be > 0 and smoothing_radius_m >= 0");
  }
  if (threads < 0) return InvalidArgument("features: threads must be >= 0 (0 = all)");
  return Status::Ok();
}

std::size_t CloudFeatures::ValidCount() const {
  return static_cast<std::size_t>(std::count(valid.begin(), valid.end(), std::uint8_t{1}));
}

std::size_t CloudFeatures::MemoryBytes() const {
  return cloud.size() * (sizeof(Eigen::Vector3f) * 3 + sizeof(float) + 1) +
         static_cast<std::size_t>(fpfh.size()) * sizeof(float);
}

StatusOr<CloudFeatures> ComputeFeatures(const PointCloud& cloud, const FeatureOptions& options,
                                        const CloudScale* known_scale) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (cloud.size() < 3) {
    return FailedPrecondition("features: need at least 3 points, got " + std::to_string(cloud.size()));
  }
  const std::size_t n = cloud.size();
  CloudFeatures out;
  out.cloud = cloud;
  out.scale = known_scale != nullptr ? *known_scale : EstimateCloudScale(cloud);
  const double voxel = out.scale.voxel_equivalent_m();
  out.normal_radius_m = options.normal_radius_m > 0.0 ? options.normal_radius_m
                                                      : options.normal_radius_voxels * voxel;
  out.feature_radius_m = options.feature_radius_m > 0.0 ? options.feature_radius_m
                                                        : options.feature_radius_voxels * voxel;
  if (!(out.normal_radius_m > 0.0) || !(out.feature_radius_m > 0.0)) {
    return FailedPrecondition("features: the points coincide (zero spacing); no radius can be derived");
  }
  const int threads = internal::ResolveThreadCount(options.threads);
  using Clock = std::chrono::steady_clock;
  using internal::MsSince;
  auto phase_start = Clock::now();
  const Eigen::Vector3f centroid = Centroid(cloud).cast<float>();
  const float normal_r2 = static_cast<float>(out.normal_radius_m * out.normal_radius_m);
  out.smoothing_radius_m = options.smoothing_radius_m > 0.0 ? options.smoothing_radius_m
                                                            : options.smoothing_radius_voxels * voxel;
  // Without descriptors no pass reads beyond the normal and smoothing radii.
  const double search_radius = options.descriptors ? std::max(out.feature_radius_m, out.normal_radius_m)
                                                   : std::max(out.smoothing_radius_m, out.normal_radius_m);
  const internal::RadiusGrid grid(cloud, search_radius);
  const double grid_ms = MsSince(phase_start);
  const float smoothing_r2 = static_cast<float>(out.smoothing_radius_m * out.smoothing_radius_m);

  // Pass 1: neighbourhoods and normals. Only the descriptors' passes read the neighbour
  // lists again; without them each point's list is used once, where it is found.
  thread_local internal::KeptScratch<unsigned char> kept_neighbor_slots;
  std::optional<NeighborLists> kept_neighbors;
  if (options.descriptors) {
    kept_neighbors.emplace(n, static_cast<std::size_t>(options.max_feature_neighbors), &kept_neighbor_slots);
  }
  out.normals.assign(n, Eigen::Vector3f::Zero());
  out.surface_variation.assign(n, 1.f);
  out.smoothed_points = cloud.points;
  out.valid.assign(n, 0);
  internal::ParallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      thread_local std::vector<Neighbor> found;
      grid.Neighbors(cloud.points[i], options.max_feature_neighbors, &found);
      if (kept_neighbors) kept_neighbors->Set(i, found);
      // Sums of p and p p^T over the neighbours inside the normal radius, relative to the
      // query point (keeps the covariance well conditioned far from the origin).
      thread_local internal::LocalOffsets offsets;
      internal::GatherLocalOffsets(cloud, i, found.data(), found.data() + found.size(), normal_r2, &offsets);
      const int count = offsets.count();
      if (count < 3) continue;
      const internal::OffsetMoments moments = internal::SumOffsetMoments(offsets);
      const Eigen::Vector3d mean = moments.sum / static_cast<double>(count);
      const Eigen::Matrix3d cov = moments.second / static_cast<double>(count) - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
      eig.computeDirect(cov);
      const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
      const double sum = lambda.sum();
      if (!(sum > 0.0) || !eig.eigenvectors().allFinite()) continue;
      Eigen::Vector3f normal = eig.eigenvectors().col(0).cast<float>().normalized();
      out.normals[i] = normal;
      out.surface_variation[i] = static_cast<float>(lambda[0] / sum);
      out.valid[i] = 1;
      SmoothOntoLocalSurface(cloud, i, smoothing_r2, found, &out.smoothed_points[i]);
    }
  });

  const double search_ms = MsSince(phase_start);
  if (!options.descriptors) {
    spdlog::debug("features: {} points, surface only, scale+search+normals {:.1f} ms", n, search_ms);
    if (out.ValidCount() == 0) {
      return FailedPrecondition("features: no point has 3 neighbours within the normal radius " +
                                std::to_string(out.normal_radius_m) + " m");
    }
    return out;
  }
  const NeighborLists& neighbors = *kept_neighbors;
  phase_start = Clock::now();
  OrientNormalsConsistently(cloud, centroid, MstEdges(neighbors, n, normal_r2, out.valid, threads), out.valid,
                            &out.normals);
  const double orient_ms = MsSince(phase_start);
  phase_start = Clock::now();

  // Pass 2: SPFH of every valid point against its valid neighbours, whose positions and
  // normals are gathered into arrays first so that the pair features vectorize.
  thread_local internal::KeptScratch<unsigned char> kept_spfh_slots;
  const ScratchSlots<float> spfh_slots(&kept_spfh_slots, static_cast<std::size_t>(kFpfhDimension) * n);
  Eigen::Map<Eigen::MatrixXf> spfh(spfh_slots.data(), kFpfhDimension, static_cast<Eigen::Index>(n));
  spfh.setZero();
  std::vector<std::uint8_t> isolated(n, 0);
  internal::ParallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    std::vector<float> gathered(static_cast<std::size_t>(6 * options.max_feature_neighbors));
    std::vector<std::int32_t> bins(static_cast<std::size_t>(4 * options.max_feature_neighbors));
    const std::size_t cap = static_cast<std::size_t>(options.max_feature_neighbors);
    const internal::NeighborArrays arrays{gathered.data(), gathered.data() + cap, gathered.data() + 2 * cap,
                                          gathered.data() + 3 * cap, gathered.data() + 4 * cap, gathered.data() + 5 * cap};
    std::int32_t* const b1 = bins.data();
    std::int32_t* const b2 = b1 + cap;
    std::int32_t* const b3 = b2 + cap;
    std::int32_t* const usable = b3 + cap;
    for (std::size_t i = begin; i < end; ++i) {
      if (!out.valid[i]) continue;
      std::size_t k = 0;
      for (const auto& nb : neighbors.Of(i)) {
        if (nb.index == i || !out.valid[nb.index]) continue;
        const Eigen::Vector3f& q = cloud.points[nb.index];
        const Eigen::Vector3f& m = out.normals[nb.index];
        gathered[k] = q.x();
        gathered[cap + k] = q.y();
        gathered[2 * cap + k] = q.z();
        gathered[3 * cap + k] = m.x();
        gathered[4 * cap + k] = m.y();
        gathered[5 * cap + k] = m.z();
        ++k;
      }
      internal::BinPairFeatures(cloud.points[i].data(), out.normals[i].data(), arrays, static_cast<int>(k), b1, b2, b3,
                                usable);
      int pairs = 0;
      float* h = spfh.col(static_cast<Eigen::Index>(i)).data();
      for (std::size_t j = 0; j < k; ++j) {
        if (!usable[j]) continue;
        h[b1[j]] += 1.f;
        h[kBins + b2[j]] += 1.f;
        h[2 * kBins + b3[j]] += 1.f;
        ++pairs;
      }
      if (pairs == 0) {
        isolated[i] = 1;  // no feature; other threads still read valid[i] in this pass
        continue;
      }
      const float increment = 100.f / static_cast<float>(pairs);
      for (int c = 0; c < kFpfhDimension; ++c) h[c] *= increment;
    }
  });

  for (std::size_t i = 0; i < n; ++i) {
    if (isolated[i]) out.valid[i] = 0;
  }
  const double spfh_ms = MsSince(phase_start);
  phase_start = Clock::now();
  // Pass 3: FPFH = own SPFH + distance-weighted, block-normalized neighbour SPFHs.
  out.fpfh = Eigen::MatrixXf::Zero(kFpfhDimension, static_cast<Eigen::Index>(n));
  internal::ParallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> index(static_cast<std::size_t>(options.max_feature_neighbors));
    std::vector<float> squared_distance(index.size());
    for (std::size_t i = begin; i < end; ++i) {
      if (!out.valid[i]) continue;
      Eigen::Matrix<float, kFpfhDimension, 1> acc = Eigen::Matrix<float, kFpfhDimension, 1>::Zero();
      int count = 0;
      for (const auto& nb : neighbors.Of(i)) {
        if (nb.index == i || nb.squared_distance == 0.f || !out.valid[nb.index]) continue;
        index[static_cast<std::size_t>(count)] = nb.index;
        squared_distance[static_cast<std::size_t>(count)] = nb.squared_distance;
        ++count;
      }
      internal::SumWeightedHistograms(spfh.data(), kFpfhDimension, index.data(), squared_distance.data(), count,
                                      acc.data());
      for (int b = 0; b < 3; ++b) {
        const float sum = acc.segment<kBins>(b * kBins).sum();
        if (sum > 0.f) acc.segment<kBins>(b * kBins) *= 100.f / sum;
      }
      out.fpfh.col(static_cast<Eigen::Index>(i)) = acc + spfh.col(static_cast<Eigen::Index>(i));
    }
  });

  spdlog::debug("features: {} points, grid {:.1f} ms, search+normals+smoothing {:.1f} ms, orient {:.1f} ms, "
                "spfh {:.1f} ms, fpfh {:.1f} ms",
                n, grid_ms, search_ms - grid_ms, orient_ms, spfh_ms, MsSince(phase_start));
  if (out.ValidCount() == 0) {
    return FailedPrecondition("features: no point has 3 neighbours within the normal radius " +
                              std::to_string(out.normal_radius_m) + " m");
  }
  return out;
}

}  // namespace adpro
