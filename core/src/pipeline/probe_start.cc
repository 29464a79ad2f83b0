#include "adpro/pipeline/probe_start.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "adpro/geometry/vertical_turn.h"
#include "adpro/registration/feature_cache.h"
#include "elapsed_ms.h"

namespace adpro {

using internal::MsSince;

Status ProbeStartOptions::Validate() const {
  if (!(std::isfinite(crop_margin_m) && crop_margin_m > 0.0 && crop_margin_m <= 1.0)) {
    return InvalidArgument("probe_start.crop_margin_m must be in (0, 1] m");
  }
  if (!(min_fitness >= 0.0 && min_fitness <= 1.0)) return InvalidArgument("probe_start.min_fitness must be in [0, 1]");
  if (!(confirm_below_fitness >= 0.0 && confirm_below_fitness <= 1.0)) {
    return InvalidArgument("probe_start.confirm_below_fitness must be in [0, 1] (0 = off)");
  }
  if (draws < 1 || draws > 16) return InvalidArgument("probe_start.draws must be in [1, 16]");
  if (points != 0 && points < 32) return InvalidArgument("probe_start.points must be 0 (the registration's) or >= 32");
  if (!(std::isfinite(search_radius_m) && search_radius_m >= 0.0 && search_radius_m <= 10.0)) {
    return InvalidArgument("probe_start.search_radius_m must be in [0, 10] m (0 = off)");
  }
  if (!(search_min_fitness >= 0.0 && search_min_fitness <= 1.0)) {
    return InvalidArgument("probe_start.search_min_fitness must be in [0, 1]");
  }
  if (!(search_crop_refine_min_fitness >= 0.0 && search_crop_refine_min_fitness <= 1.0)) {
    return InvalidArgument("probe_start.search_crop_refine_min_fitness must be in [0, 1] (0 = off)");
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

Eigen::AlignedBox3f BoundingBox(const PointCloud& cloud) {
  Eigen::AlignedBox3f box;  // empty
  for (const auto& p : cloud.points) box.extend(p);
  return box;
}

PointCloud SceneInBox(const PointCloud& scene, const Eigen::AlignedBox3f& box, double margin_m) {
  PointCloud out;
  if (box.isEmpty()) return out;
  const Eigen::Vector3f margin = Eigen::Vector3f::Constant(static_cast<float>(margin_m));
  const Eigen::Vector3f lo = box.min() - margin, hi = box.max() + margin;
  for (const auto& p : scene.points) {
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) out.points.push_back(p);
  }
  return out;
}

PointCloud SceneAround(const PointCloud& scene, const PointCloud& placed, double margin_m) {
  return SceneInBox(scene, BoundingBox(placed), margin_m);
}

namespace {

// The registration's options with the features reduced to what the refinement reads, and
// `points` per cloud (0: the registration's own).
RegistrationOptions WithoutDescriptors(const RegistrationOptions& registration, std::size_t points) {
  RegistrationOptions local = registration;
  local.features.descriptors = false;
  if (points > 0) local.num_points = points;
  return local;
}

// ... as the probe start refines with them: its cloud size.
RegistrationOptions LocalRefinementOptions(const RegistrationOptions& registration, const ProbeStartOptions& options) {
  return WithoutDescriptors(registration, options.points);
}

// ... as it screens a start (the turns, the other draws): fewer points, fewer iterations.
RegistrationOptions ScreeningOptions(const RegistrationOptions& registration, const ProbeStartOptions& options) {
  RegistrationOptions screening = LocalRefinementOptions(registration, options);
  screening.refinement.max_points = options.turn_screen_points;
  screening.refinement.outer_iterations = options.turn_screen_iterations;
  return screening;
}

Status TooFewAround(std::size_t points) {
  return FailedPrecondition("probe start: " + std::to_string(points) + " scene points around the probe's "
                            "placement, need " + std::to_string(kProbeCropMinPoints));
}

// `held` refined onto `crop` from one start; `cache` only for a request's own (the crop is
// new each time, and the held object's features depend on it).
StatusOr<RegistrationResult> RefineOneStart(const PointCloud& held, const PointCloud& crop,
                                            const RegistrationOptions& local, const Eigen::Matrix4d& start,
                                            FeatureCache* cache = nullptr) {
  if (crop.size() < kProbeCropMinPoints) return TooFewAround(crop.size());
  auto refined = RefineRegistration(held, crop, local, {start}, cache);
  if (!refined.ok()) return refined.status();
  return std::move((*refined)[0]);
}

}  // namespace

PointCloud ProbePlacementCrop(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                              const Pose& world_T_gripper_current, const ProbeStartOptions& options) {
  const Eigen::Matrix4d start = (probe * world_T_gripper_current.Inverse()).Matrix();
  return SceneAround(scene, TransformedCloud(held, start), options.crop_margin_m);
}

StatusOr<RegistrationResult> RefineFromProbe(const PointCloud& held, const PointCloud& crop, const Pose& probe,
                                             const Pose& world_T_gripper_current,
                                             const RegistrationOptions& registration, const ProbeStartOptions& options,
                                             FeatureCache* cache) {
  const Eigen::Matrix4d start = (probe * world_T_gripper_current.Inverse()).Matrix();
  return RefineOneStart(held, crop, LocalRefinementOptions(registration, options), start, cache);
}

StatusOr<RegistrationResult> RefineOnSearchCrop(const PointCloud& held, const PointCloud& crop,
                                                const Eigen::Matrix4d& target_T_source,
                                                const RegistrationOptions& registration) {
  return RefineOneStart(held, crop, WithoutDescriptors(registration, 0), target_T_source);
}

StatusOr<ProbeTurnsResult> RefineFromProbeTurns(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                                                const Pose& world_T_gripper_current,
                                                const RegistrationOptions& registration,
                                                const ProbeStartOptions& options,
                                                const std::vector<Pose>& other_draws) {
  if (options.turns < 1 && other_draws.empty()) {
    return InvalidArgument("probe start: turns must be >= 1 (or other draws given) to refine other starts");
  }
  const auto begin = std::chrono::steady_clock::now();
  const Eigen::Matrix4d start = (probe * world_T_gripper_current.Inverse()).Matrix();
  const Eigen::Vector3d center = Centroid(TransformedCloud(held, start));
  std::vector<Eigen::Matrix4d> starts;
  Eigen::AlignedBox3f box;  // around every start's placement: one crop holds them all
  for (int k = 0; k <= options.turns; ++k) {  // k = 0: the probe's own, compared on the same crop
    starts.push_back(TurnAboutVertical(center, 2.0 * M_PI * k / (options.turns + 1)) * start);
    box.extend(BoundingBox(TransformedCloud(held, starts.back())));
  }
  const std::size_t first_draw_start = starts.size();
  for (const Pose& draw : other_draws) {
    const Eigen::Matrix4d draw_start = (draw * world_T_gripper_current.Inverse()).Matrix();
    const PointCloud placed = TransformedCloud(held, draw_start);
    starts.push_back(draw_start);
    box.extend(BoundingBox(placed));
  }
  const PointCloud around = SceneInBox(scene, box, options.crop_margin_m);
  if (around.size() < kProbeCropMinPoints) return TooFewAround(around.size());
  // Screen every start, then refine the best fully from where its screening left it; the
  // features are computed once (a cache of this call's two clouds).
  FeatureCache features(FeatureCacheOptions{/*max_entries=*/2});
  const auto screening_begin = std::chrono::steady_clock::now();
  auto screened = RefineRegistration(held, around, ScreeningOptions(registration, options), starts, &features);
  if (!screened.ok()) return screened.status();
  const double screening_ms = MsSince(screening_begin);
  int best = -1;
  for (std::size_t k = 0; k < screened->size(); ++k) {
    const StatusOr<RegistrationResult>& r = (*screened)[k];
    if (!r.ok()) continue;
    if (best < 0 || r->fitness > (*screened)[static_cast<std::size_t>(best)]->fitness) best = static_cast<int>(k);
  }
  if (best < 0) return (*screened)[0].status();
  const RegistrationResult& winner = *(*screened)[static_cast<std::size_t>(best)];
  auto refined =
      RefineRegistration(held, around, LocalRefinementOptions(registration, options), {winner.target_T_source}, &features);
  if (!refined.ok()) return refined.status();
  if (!(*refined)[0].ok()) return (*refined)[0].status();
  const bool a_draw = static_cast<std::size_t>(best) >= first_draw_start;
  ProbeTurnsResult out{std::move(*(*refined)[0]), a_draw ? 0 : best,
                       a_draw ? best - static_cast<int>(first_draw_start) + 1 : 0};
  out.refined.coarse_target_T_source = starts[static_cast<std::size_t>(best)];
  out.refined.attempts = static_cast<int>(starts.size());
  out.refined.answer_attempt = best + 1;
  out.refined.source_features_cached = winner.source_features_cached;
  out.refined.target_features_cached = winner.target_features_cached;
  out.refined.time_ms.features += winner.time_ms.features;
  // The screening's wall time less its features (its starts may have run side by side): it
  // includes building the crop's search trees, which the per-start times did not.
  out.refined.time_ms.refine += std::max(0.0, screening_ms - winner.time_ms.features);
  out.refined.time_ms.total = MsSince(begin);
  return out;
}

StatusOr<ProbeTurnsResult> ConfirmProbePlacement(const PointCloud& held, const PointCloud& crop,
                                                 const RegistrationResult& placed,
                                                 const Pose& world_T_gripper_current,
                                                 const RegistrationOptions& registration,
                                                 const ProbeStartOptions& options,
                                                 const std::vector<Pose>& other_draws, FeatureCache* cache) {
  const auto begin = std::chrono::steady_clock::now();
  if (crop.size() < kProbeCropMinPoints) return TooFewAround(crop.size());
  // The alternatives: half a turn first, then the other draws.
  const Eigen::Vector3d center = Centroid(TransformedCloud(held, placed.target_T_source));
  std::vector<Eigen::Matrix4d> starts = {TurnAboutVertical(center, M_PI) * placed.target_T_source};
  for (const Pose& draw : other_draws) starts.push_back((draw * world_T_gripper_current.Inverse()).Matrix());
  auto screened = RefineRegistration(held, crop, ScreeningOptions(registration, options), starts, cache);
  if (!screened.ok()) return screened.status();
  int best = -1;
  for (std::size_t k = 0; k < screened->size(); ++k) {
    const StatusOr<RegistrationResult>& r = (*screened)[k];
    if (r.ok() && (best < 0 || r->fitness > (*screened)[static_cast<std::size_t>(best)]->fitness)) {
      best = static_cast<int>(k);
    }
  }
  ProbeTurnsResult out{placed, 0, 0};
  if (best < 0) return out;
  // The best alternative is refined even when its screening scores below the placement: the
  // placement has converged and a few screening iterations have not (validation chose this).
  auto refined = RefineRegistration(held, crop, LocalRefinementOptions(registration, options),
                                    {(*screened)[static_cast<std::size_t>(best)]->target_T_source}, cache);
  if (!refined.ok()) return refined.status();
  if (!(*refined)[0].ok() || (*refined)[0]->fitness <= placed.fitness) return out;
  out.refined = std::move(*(*refined)[0]);
  out.turn = best == 0 ? 1 : 0;
  out.draw = best == 0 ? 0 : best;
  out.refined.coarse_target_T_source = starts[static_cast<std::size_t>(best)];
  out.refined.attempts = static_cast<int>(starts.size());
  out.refined.answer_attempt = best + 1;
  out.refined.time_ms.total = MsSince(begin);
  return out;
}

}  // namespace adpro
