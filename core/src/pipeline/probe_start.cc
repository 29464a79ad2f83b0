#include "adpro/pipeline/probe_start.h"

#include <cmath>
#include <string>
#include <vector>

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

StatusOr<RegistrationResult> RefineFromProbe(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                                             const Pose& world_T_gripper_current,
                                             const RegistrationOptions& registration, const ProbeStartOptions& options) {
  const Eigen::Matrix4d start = (probe * world_T_gripper_current.Inverse()).Matrix();
  const PointCloud around = SceneAround(scene, TransformedCloud(held, start), options.crop_margin_m);
  if (around.size() < kProbeCropMinPoints) {
    return FailedPrecondition("probe start: " + std::to_string(around.size()) + " scene points around the probe's "
                              "placement, need " + std::to_string(kProbeCropMinPoints));
  }
  RegistrationOptions local = registration;
  local.features.descriptors = false;
  if (options.points > 0) local.num_points = options.points;
  auto refined = RefineRegistration(held, around, local, {start}, nullptr);
  if (!refined.ok()) return refined.status();
  return std::move((*refined)[0]);
}

}  // namespace adpro
