#include "adpro/pipeline/probe_start.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "adpro/registration/feature_cache.h"

namespace adpro {

Status ProbeStartOptions::Validate() const {
  if (!(std::isfinite(crop_margin_m) && crop_margin_m > 0.0 && crop_margin_m <= 1.0)) {
    return InvalidArgument("probe_start.crop_margin_m must be in (0, 1] m");
  }
  if (!(min_fitness >= 0.0 && min_fitness <= 1.0)) return InvalidArgument("probe_start.min_fitness must be in [0, 1]");
  if (points != 0 && points < 32) return InvalidArgument("probe_start.points must be 0 (the registration's) or >= 32");
  if (!(std::isfinite(search_radius_m) && search_radius_m >= 0.0 && search_radius_m <= 10.0)) {
    return InvalidArgument("probe_start.search_radius_m must be in [0, 10] m (0 = off)");
  }
  if (!(search_min_fitness >= 0.0 && search_min_fitness <= 1.0)) {
    return InvalidArgument("probe_start.search_min_fitness must be in [0, 1]");
  }
  if (turns < 0 || turns > 35) return InvalidArgument("probe_start.turns must be in [0, 35] (0 = off)");
  if (!(turn_min_fitness >= 0.0 && turn_min_fitness <= 1.0)) {
    return InvalidArgument("probe_start.turn_min_fitness must be in [0, 1]");
  }
  if (turn_screen_points < 16) return InvalidArgument("probe_start.turn_screen_points must be >= 16");
  if (turn_screen_iterations < 1 || turn_screen_iterations > 100) {
    return InvalidArgument("probe_start.turn_screen_iterations must be in [1, 100]");
  }
  return Status::Ok();
}

PointCloud SceneNear(const PointCloud& scene, const Eigen::Vector3d& center, double radius_m) {
  const float r2 = static_cast<float>(radius_m * radius_m);
  PointCloud out;
  for (const auto& p : scene.points) {
    const float dx = p.x() - static_cast<float>(center.x()), dy = p.y() - static_cast<float>(center.y());
    if (dx * dx + dy * dy <= r2) out.points.push_back(p);
  }
  return out;
}

PointCloud SceneAround(const PointCloud& scene, const PointCloud& placed, double margin_m) {
  PointCloud out;
  if (placed.points.empty()) return out;
  Eigen::Vector3f lo = placed.points.front(), hi = lo;
  for (const auto& p : placed.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3f margin = Eigen::Vector3f::Constant(static_cast<float>(margin_m));
  lo -= margin;
  hi += margin;
  for (const auto& p : scene.points) {
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) out.points.push_back(p);
  }
  return out;
}

namespace {

// The registration's options as the probe start refines with them: the features reduced to
// what the refinement reads, and the cloud size of the probe start.
RegistrationOptions LocalRefinementOptions(const RegistrationOptions& registration, const ProbeStartOptions& options) {
  RegistrationOptions local = registration;
  local.features.descriptors = false;
  if (options.points > 0) local.num_points = options.points;
  return local;
}

Status TooFewAround(std::size_t points) {
  return FailedPrecondition("probe start: " + std::to_string(points) + " scene points around the probe's "
                            "placement, need " + std::to_string(kProbeCropMinPoints));
}

}  // namespace

StatusOr<RegistrationResult> RefineFromProbe(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                                             const Pose& world_T_gripper_current,
                                             const RegistrationOptions& registration, const ProbeStartOptions& options) {
  const Eigen::Matrix4d start = (probe * world_T_gripper_current.Inverse()).Matrix();
  const PointCloud around = SceneAround(scene, TransformedCloud(held, start), options.crop_margin_m);
  if (around.size() < kProbeCropMinPoints) return TooFewAround(around.size());
  auto refined = RefineRegistration(held, around, LocalRefinementOptions(registration, options), {start}, nullptr);
  if (!refined.ok()) return refined.status();
  return std::move((*refined)[0]);
}

StatusOr<RegistrationResult> RefineFromProbeTurns(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                                                  const Pose& world_T_gripper_current,
                                                  const RegistrationOptions& registration,
                                                  const ProbeStartOptions& options) {
  if (options.turns < 1) return InvalidArgument("probe start: turns is 0");
  const Eigen::Matrix4d start = (probe * world_T_gripper_current.Inverse()).Matrix();
  const PointCloud placed = TransformedCloud(held, start);
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  for (const auto& p : placed.points) center += p.cast<double>();
  center /= static_cast<double>(std::max<std::size_t>(placed.size(), 1));
  std::vector<Eigen::Matrix4d> starts;
  PointCloud all_placed;  // every turned placement, for the crop's box
  for (int k = 0; k <= options.turns; ++k) {  // k = 0: the probe's own, compared on the same crop
    const double angle = 2.0 * M_PI * k / (options.turns + 1);
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
    turn.topLeftCorner<3, 3>() = r;
    turn.topRightCorner<3, 1>() = center - r * center;
    starts.push_back(turn * start);
    const PointCloud turned = TransformedCloud(held, starts.back());
    all_placed.points.insert(all_placed.points.end(), turned.points.begin(), turned.points.end());
  }
  const PointCloud around = SceneAround(scene, all_placed, options.crop_margin_m);
  if (around.size() < kProbeCropMinPoints) return TooFewAround(around.size());
  // Screen every start, then refine the best fully from where its screening left it; the
  // features are computed once (a cache of this call's two clouds).
  RegistrationOptions screening = LocalRefinementOptions(registration, options);
  screening.refinement.max_points = options.turn_screen_points;
  screening.refinement.outer_iterations = options.turn_screen_iterations;
  FeatureCache features(FeatureCacheOptions{/*max_entries=*/2});
  auto screened = RefineRegistration(held, around, screening, starts, &features);
  if (!screened.ok()) return screened.status();
  const RegistrationResult* best = nullptr;
  for (const StatusOr<RegistrationResult>& r : *screened) {
    if (r.ok() && (best == nullptr || r->fitness > best->fitness)) best = &*r;
  }
  if (best == nullptr) return (*screened)[0].status();
  auto refined =
      RefineRegistration(held, around, LocalRefinementOptions(registration, options), {best->target_T_source}, &features);
  if (!refined.ok()) return refined.status();
  return std::move((*refined)[0]);
}

}  // namespace adpro
