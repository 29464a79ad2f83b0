// Normals and FPFH features (Rusu et al. 2009) of a cloud, the input of FGR.
//
// One radius search per point (at the FPFH radius, sorted) serves both passes: the normal
// uses the neighbours inside the smaller normal radius, the SPFH and FPFH the whole list.
// Each point's SPFH is computed once and reused by every neighbour's FPFH; the passes run
// on `threads` threads.
//
//   SPFH(p)  = histograms (11 bins each) of the Darboux-frame angles (f1 = theta in [-pi, pi],
//              f2 = alpha in [-1, 1], f3 = phi in [-1, 1]) of p against each neighbour,
//              each pair adding 100 / (k - 1) to its bins.
//   FPFH(p)  = SPFH(p) + per 11-bin block, normalized to sum 100:
//              sum_{q in N(p), q != p} SPFH(q) / |p - q|^2
// This is the paper's form with the point's own SPFH added (as Open3D does; PCL drops it).
//
// Normals are oriented consistently along the surface (minimum spanning tree propagation,
// Hoppe et al. 1992) and then, per connected piece, outward from the centroid on balance.
// Both rules move with the cloud under any rigid transform, which a fixed viewpoint does
// not, so the same surface gets the same features before and after a motion (FPFH
// changes sign with the normals).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"
#include "adpro/registration/point_spacing.h"
#include "adpro/status.h"

namespace adpro {

inline constexpr int kFpfhDimension = 33;

struct FeatureOptions {
  // Radii in meters; 0 derives them from the cloud's scale (CloudScale::voxel_equivalent_m)
  // in the FGR guide's ratio voxel : normal : feature = 1 : normal_radius_voxels :
  // feature_radius_voxels. An explicit radius overrides the derived one.
  double normal_radius_m = 0.0;
  double feature_radius_m = 0.0;
  double normal_radius_voxels = 4.0;
  double feature_radius_voxels = 5.0;
  // Nearest neighbours kept inside the feature radius (caps the cost on dense clouds).
  int max_feature_neighbors = 100;
  // Radius of the neighbourhood each point is moved onto the fitted surface of, for
  // CloudFeatures::smoothed_points: smoothing_radius_m, or smoothing_radius_voxels of the
  // scale when that is 0.
  double smoothing_radius_m = 0.0;
  double smoothing_radius_voxels = 3.0;
  // Worker threads; 0 = one per hardware thread.
  int threads = 0;
  // false: only what a refinement reads (normals, unoriented, surface variation and the
  // smoothed points), from a search at the normal and smoothing radii; no orientation, no
  // SPFH or FPFH (fpfh stays empty). A refinement from a known start needs no matching,
  // and the descriptors are most of the cost. The surface is the full path's as long as
  // the smoothing radius is within the feature radius (the full path searches that far).
  bool descriptors = true;

  Status Validate() const;
};

struct CloudFeatures {
  PointCloud cloud;                          // the points the features describe
  std::vector<Eigen::Vector3f> normals;      // unit, consistently oriented
  std::vector<float> surface_variation;      // lambda_min / (sum of lambdas), 0 = flat
  // Each point moved along the local normal onto a quadric height field fitted to its
  // neighbours within the smoothing radius (moving least squares of degree 2; the plane
  // where there are fewer than 12): most of its sensor noise along the normal is gone,
  // and that noise is what the refinement's point-to-plane residual measures. A plane
  // alone would sit inside curved surfaces (1.1 -> 4.5 deg on bun0 -> bun4 at 3 voxels).
  std::vector<Eigen::Vector3f> smoothed_points;
  std::vector<std::uint8_t> valid;           // 0 where the neighbourhood was too small
  Eigen::MatrixXf fpfh;                      // 33 x N, column i describes point i (0 x 0 without descriptors)
  CloudScale scale;
  double normal_radius_m = 0.0;
  double feature_radius_m = 0.0;
  double smoothing_radius_m = 0.0;

  std::size_t size() const { return cloud.size(); }
  std::size_t ValidCount() const;
  std::size_t MemoryBytes() const;
};

// Fails with kInvalidArgument on invalid options and kFailedPrecondition when the cloud
// has fewer than 3 points or no point has a usable neighbourhood.
// `known_scale`, when given, is the cloud's EstimateCloudScale (saves recomputing it).
StatusOr<CloudFeatures> ComputeFeatures(const PointCloud& cloud, const FeatureOptions& options,
                                        const CloudScale* known_scale = nullptr);

}  // namespace adpro
