#include "adpro/diffusion/chamfer_guidance.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include <Eigen/Geometry>

namespace adpro {

Eigen::Matrix<double, 6, 1> Rotation6dGradient(const Eigen::Matrix<double, 6, 1>& a, const Eigen::Matrix3d& dl_dr) {
  // Forward: x = a1/|a1|, u = x cross a2, z = u/|u|, y = z cross x, R = [x y z].
  // Backward, with g_* = d L / d *, using a.(b x c) = b.(c x a) = c.(a x b):
  //   <G1, d(z x x)> = <dz, x x G1> + <dx, G1 x z>
  //   g_x = G0 + G1 x z,  g_z = G2 + x x G1
  //   g_u = (I - z z^T) g_z / |u|
  //   <g_u, d(x x a2)> = <dx, a2 x g_u> + <da2, g_u x x>
  //   g_a1 = (I - x x^T)(g_x + a2 x g_u) / |a1|,  g_a2 = g_u x x
  const Eigen::Vector3d a1 = a.head<3>();
  const Eigen::Vector3d a2 = a.tail<3>();
  const double n1 = a1.norm();
  const Eigen::Vector3d x = a1 / n1;
  const Eigen::Vector3d u = x.cross(a2);
  const double nu = u.norm();
  const Eigen::Vector3d z = u / nu;
  const Eigen::Vector3d g0 = dl_dr.col(0), g1 = dl_dr.col(1), g2 = dl_dr.col(2);
  Eigen::Vector3d gx = g0 + g1.cross(z);
  const Eigen::Vector3d gz = g2 + x.cross(g1);
  const Eigen::Vector3d gu = (gz - z * z.dot(gz)) / nu;
  gx += a2.cross(gu);
  Eigen::Matrix<double, 6, 1> out;
  out.head<3>() = (gx - x * x.dot(gx)) / n1;
  out.tail<3>() = gu.cross(x);
  return out;
}

namespace {

// The whole scene's tree, when needed: asked a few points per request at most, so large
// leaves that build fast (docs/policy.md, "The guidance's scene tree").
constexpr int kSceneTreeLeafSize = 64;
// The crop around the moved gripper: its box widened by this much. A gripper point whose
// nearest scene point in the crop is nearer than the crop's walls has that point as its
// nearest in the whole scene; a wider crop answers more points and costs more to build.
constexpr float kCropMarginM = 0.05f;

}  // namespace

ChamferGuidance::ChamferGuidance(const PointCloud& gripper_world, const Pose& world_T_gripper_current,
                                 const PointCloud& scene_world, const WorkspaceBounds& bounds,
                                 const ChamferOptions& options)
    : scene_(scene_world), bounds_(bounds), options_(options) {
  const Pose gripper_T_world = world_T_gripper_current.Inverse();
  gripper_local_.points.reserve(gripper_world.size());
  for (const auto& p : gripper_world.points) {
    gripper_local_.points.push_back(gripper_T_world.Apply(p.cast<double>()).cast<float>());
  }
}

ChamferGuidance::~ChamferGuidance() = default;

const PointKdTree& ChamferGuidance::WholeSceneTree() const {
  std::call_once(scene_tree_once_, [this] { scene_tree_ = std::make_unique<PointKdTree>(scene_, kSceneTreeLeafSize); });
  return *scene_tree_;
}

std::size_t ChamferGuidance::whole_scene_queries() const { return whole_scene_queries_.load(); }

const ChamferGuidance::Crop& ChamferGuidance::CropAround(const std::vector<Eigen::Vector3f>& queries) const {
  std::call_once(crop_once_, [&] {
    // Built aside and moved in at the end: a build that throws leaves crop_ as it was, and
    // call_once runs it again on the next call.
    Crop crop;
    Eigen::AlignedBox3f box;
    for (const Eigen::Vector3f& q : queries) box.extend(q);
    crop.lo = box.min() - Eigen::Vector3f::Constant(kCropMarginM);
    crop.hi = box.max() + Eigen::Vector3f::Constant(kCropMarginM);
    PointCloud points;
    for (std::size_t j = 0; j < scene_.size(); ++j) {
      const Eigen::Vector3f& p = scene_.points[j];
      if ((p.array() >= crop.lo.array()).all() && (p.array() <= crop.hi.array()).all()) {
        points.points.push_back(p);
        crop.index.push_back(static_cast<std::uint32_t>(j));
      }
    }
    crop.tree = std::make_unique<PointKdTree>(points);
    crop_ = std::move(crop);
  });
  return crop_;
}

std::vector<std::uint32_t> ChamferGuidance::NearestScenePoints(const std::vector<Eigen::Vector3f>& queries) const {
  const Crop& crop = CropAround(queries);
  std::vector<std::uint32_t> nearest(queries.size());
  std::size_t whole = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Eigen::Vector3f& q = queries[i];
    // Every scene point outside the crop is at least `wall` from q (beyond one of its
    // walls) when q is inside it.
    const float wall = std::min((q - crop.lo).minCoeff(), (crop.hi - q).minCoeff());
    if (wall > 0.f) {
      // A little below wall^2, for the roundings of the two squared distances. The search
      // is bounded by it (the largest float below it: the same point as unbounded when
      // that one is nearer), so it stops early where the crop cannot prove the answer.
      const float accept2 = wall * wall * 0.9999f;
      const Neighbor nn = crop.tree->Nearest1Within(q, std::nextafter(accept2, 0.f));
      if (nn.squared_distance < accept2) {
        nearest[i] = crop.index[nn.index];
        continue;
      }
    }
    nearest[i] = WholeSceneTree().Nearest1(q).index;
    ++whole;
  }
  if (whole > 0) whole_scene_queries_ += whole;
  return nearest;
}

StatusOr<ChamferValue> ChamferGuidance::Evaluate(const float* action) const {
  Rotation6d a6;
  for (int k = 0; k < 6; ++k) a6[k] = action[3 + k];
  auto rotation = RotationFromRotation6d(a6);
  if (!rotation.ok()) return rotation.status();
  const Eigen::Matrix3d r = *rotation;
  // Unclamped affine map: the gradient must not vanish just outside the workspace.
  const Eigen::Vector3d lo = bounds_.min_m, hi = bounds_.max_m;
  const Eigen::Vector3d half_span = 0.5 * (hi - lo);
  const Eigen::Vector3d t = lo + (Eigen::Vector3d(action[0], action[1], action[2]) + Eigen::Vector3d::Ones()).cwiseProduct(half_span);

  const std::size_t n = gripper_local_.size();
  std::vector<Eigen::Vector3d> moved(n);
  std::vector<Eigen::Vector3d> g(n, Eigen::Vector3d::Zero());  // d loss / d x_i
  ChamferValue value;
  std::vector<Eigen::Vector3f> queries(n);
  for (std::size_t i = 0; i < n; ++i) {
    moved[i] = r * gripper_local_.points[i].cast<double>() + t;
    queries[i] = moved[i].cast<float>();
  }
  const std::vector<std::uint32_t> nearest = NearestScenePoints(queries);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d diff = moved[i] - scene_.points[nearest[i]].cast<double>();
    const double d2 = diff.squaredNorm();
    if (options_.variant == ChamferVariant::kRobust) {
      const double mu = options_.robust_mu_m2;
      value.loss += mu * d2 / (mu + d2) / static_cast<double>(n);
      const double w = mu * mu / ((mu + d2) * (mu + d2));
      g[i] += 2.0 * w * diff / static_cast<double>(n);
    } else {
      value.loss += d2 / static_cast<double>(n);
      g[i] += 2.0 * diff / static_cast<double>(n);
    }
  }
  if (options_.variant == ChamferVariant::kSymmetric) {
    PointCloud moved_cloud;
    moved_cloud.points.reserve(n);
    for (const auto& x : moved) moved_cloud.points.push_back(x.cast<float>());
    const PointKdTree moved_tree(moved_cloud);
    const double m = static_cast<double>(scene_.size());
    for (const auto& q : scene_.points) {
      const Neighbor nn = moved_tree.Nearest1(q);
      const Eigen::Vector3d diff = moved[nn.index] - q.cast<double>();
      value.loss += diff.squaredNorm() / m;
      g[nn.index] += 2.0 * diff / m;
    }
  }
  Eigen::Vector3d dl_dt = Eigen::Vector3d::Zero();
  Eigen::Matrix3d dl_dr = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    dl_dt += g[i];
    dl_dr += g[i] * gripper_local_.points[i].cast<double>().transpose();
  }
  value.gradient.head<3>() = dl_dt.cwiseProduct(half_span);  // d t / d p_norm = (max - min) / 2
  Eigen::Matrix<double, 6, 1> a;
  a << a6[0], a6[1], a6[2], a6[3], a6[4], a6[5];
  value.gradient.tail<6>() = Rotation6dGradient(a, dl_dr);
  return value;
}

}  // namespace adpro
