// INC from the network's probe. The twin choice's probe (a few DDIM steps from pure noise,
// twin_choice.h) already places the held object near the instructed object and turn, only
// not precisely. Refining that placement locally, against the scene around it, needs
// neither descriptors nor matching, which are most of a registration's cost: when the
// refined placement fits well, it is INC's start and the global registration is skipped.
// When it does not (the probe was too far off for the refinement's basin, most often by a
// turn about the vertical), the placement is tried turned, beside the placements of the
// probe's other noise draws; only when none of those fits
// does the registration search the scene near the probe, then the whole scene, and the twin
// choice follows (RegisterAndChooseTwin). It needs the twin choice's probe: with
// twin_choice off, the probe start is off too.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/pose.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/registration/registration.h"
#include "adpro/status.h"

namespace adpro {

// Chosen on place-twin's validation split (docs/registration.md, "The probe start").
struct ProbeStartOptions {
  bool enabled = true;
  double crop_margin_m = 0.03;  // the scene within this of the held object's box as the probe places it
  double min_fitness = 0.8;     // the refined fitness that makes it INC's start
  // A placement taken below this fitness is confirmed first (ConfirmProbePlacement): its half
  // turn and the other draws' placements, screened on its own crop with its features, the best
  // refined; that replaces it only when it fits better. 0 = off. Most placements that just pass
  // min_fitness are right; the wrong ones sit 10-20 deg off in the refinement's local minimum
  // (where another draw starts nearer the truth) or half a turn off. Off by default: at 0.815
  // it gained 10 of 2400 validation episodes, but its ~3.5 ms on the 10-13% of requests in the
  // band moves the registration's median from the fast path into the band
  // (docs/registration.md, "The probe's steps, and the placement confirmed").
  double confirm_below_fitness = 0.0;
  std::size_t points = 512;     // points kept per cloud for the refinement (0: the registration's num_points)
  // The probe's noise draws, run in one batch with the first (the probe). The network is
  // unsure of the yaw about the vertical (its draws scatter by ~10 deg at the median), so
  // when the probe's placement does not fit, the other draws' placements join its turns as
  // starts of that screening (turns below), where the best of all is refined. 1 = the probe
  // only; 4 was chosen on validation (docs/registration.md, "The probe's other draws"),
  // where 8 gained little more for a dearer probe on every request; at most 16.
  int draws = 4;
  // When the refinement does not fit: the registration searches the scene within this
  // (horizontally) of the probe first, and keeps that answer when its fitness reaches
  // search_min_fitness; the whole scene only otherwise. 0 = the whole scene at once.
  double search_radius_m = 0.1;
  double search_min_fitness = 0.7;
  // Before that search: the better of the local answers (the placement, and the best of its
  // turns and the other draws) refined again on the search's crop, every point of it, without descriptors; taken
  // when it reaches this fitness (and inc_min_fitness), and the search is skipped. 0 = off.
  // Most answers refused on the small crop are right but for a partly hidden held object,
  // and the denser crop scores them as the search would score its own answer.
  double search_crop_refine_min_fitness = 0.75;
  // When the refinement does not fit, the probe's placement turned about the vertical
  // through the placed object, at `turns` angles evenly spaced over the full turn besides
  // its own, is tried before any search, with the other draws' placements (draws above):
  // each start is screened (turn_screen_points source points, turn_screen_iterations outer
  // iterations), the best fully refined, and taken when it reaches turn_min_fitness (and
  // inc_min_fitness). 0 = no turns (the screening still runs when draws > 1: the placement
  // and the other draws); at most 35 (10 deg apart: each start costs a screening). 1 (the
  // half turn) since the model reads 80 scene groups: its draws rarely miss by a quarter
  // turn, and 3 or 7 turns won no more on validation (docs/registration.md, "One turn").
  int turns = 1;
  double turn_min_fitness = 0.75;
  std::size_t turn_screen_points = 128;
  int turn_screen_iterations = 4;
  Status Validate() const;
};

// Fewer scene points than this in a crop and the probe start does not use it: the
// refinement's inlier distance is one voxel of the target's own spacing, so a sparse crop
// would score a poor placement as a good fit.
inline constexpr std::size_t kProbeCropMinPoints = 128;

// The scene points within radius_m of `center`, horizontally.
PointCloud SceneNear(const PointCloud& scene, const Eigen::Vector3d& center, double radius_m);

// The axis-aligned box around `cloud` (empty for an empty cloud).
Eigen::AlignedBox3f BoundingBox(const PointCloud& cloud);

// The scene points within margin_m of `box`.
PointCloud SceneInBox(const PointCloud& scene, const Eigen::AlignedBox3f& box, double margin_m);

// The scene points within margin_m of the axis-aligned box around `placed`.
PointCloud SceneAround(const PointCloud& scene, const PointCloud& placed, double margin_m);

// The scene within options.crop_margin_m of the box around `held` (world frame, with the
// gripper at world_T_gripper_current) as `probe` (a gripper pose) places it: the crop the
// probe's placement is refined and confirmed on.
PointCloud ProbePlacementCrop(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                              const Pose& world_T_gripper_current, const ProbeStartOptions& options);

// `held` refined onto `crop` (ProbePlacementCrop's for `probe`) from where `probe` places it:
// RefineRegistration with the features reduced to what the refinement reads
// (FeatureOptions::descriptors off) and no cache (the crop is new each time, and the held
// object's features depend on it: radii not set are derived from the coarser of the two
// clouds), except `cache` when given: a request's own, for ConfirmProbePlacement on the same
// crop. kFailedPrecondition when the crop holds fewer than kProbeCropMinPoints. The caller
// compares the fitness with options.min_fitness.
StatusOr<RegistrationResult> RefineFromProbe(const PointCloud& held, const PointCloud& crop, const Pose& probe,
                                             const Pose& world_T_gripper_current,
                                             const RegistrationOptions& registration, const ProbeStartOptions& options,
                                             FeatureCache* cache = nullptr);

// `held` refined onto `crop` from `target_T_source`, with the registration's cloud size and
// the features reduced to what the refinement reads: the local answer scored as the search
// on the same crop (RegisterClouds) scores its own. kFailedPrecondition below
// kProbeCropMinPoints.
StatusOr<RegistrationResult> RefineOnSearchCrop(const PointCloud& held, const PointCloud& crop,
                                                const Eigen::Matrix4d& target_T_source,
                                                const RegistrationOptions& registration);

struct ProbeTurnsResult {
  // The winner, fully refined. Its attempts count every start screened, answer_attempt is
  // its start's place in that order (turn + 1, or turns + 1 + draw for another draw), coarse_target_T_source is the winning start, time_ms covers the screening.
  RegistrationResult refined;
  // Which start won: 0 the probe's own placement (on the larger crop of all the turns),
  // k > 0 the placement turned by k / (turns + 1) of a full turn (ConfirmProbePlacement,
  // which tries only the half turn: 1).
  int turn = 0;
  // Which start won among the other draws: 0 the probe or one of its turns, d > 0
  // other_draws[d - 1] as that draw placed it (turn is then 0).
  int draw = 0;
};

// The probe's placement and the turned starts above, then the placements of `other_draws`
// (the probe's other noise draws, options.draws), all refined against the scene around the
// union of their boxes (crop_margin_m), with the features computed once: the best screened
// start, fully refined. kInvalidArgument when options.turns < 1 and there are no other
// draws; kFailedPrecondition as RefineFromProbe.
StatusOr<ProbeTurnsResult> RefineFromProbeTurns(const PointCloud& held, const PointCloud& scene, const Pose& probe,
                                                const Pose& world_T_gripper_current,
                                                const RegistrationOptions& registration,
                                                const ProbeStartOptions& options,
                                                const std::vector<Pose>& other_draws = {});

// The placement `placed` (RefineFromProbe's answer on `crop`, its features left in `cache`)
// against its alternatives on the same crop, with the crop's features from `cache`: `placed`
// turned half a turn about the vertical through the placed object, and the placements of
// `other_draws`, each screened as RefineFromProbeTurns screens (turn_screen_points,
// turn_screen_iterations); the best fully refined. The result is that refinement (turn = 1:
// the half turn; draw = d: other_draws[d - 1]) when it fits better than `placed`, else
// `placed` (turn = draw = 0). kFailedPrecondition as RefineFromProbe.
StatusOr<ProbeTurnsResult> ConfirmProbePlacement(const PointCloud& held, const PointCloud& crop,
                                                 const RegistrationResult& placed,
                                                 const Pose& world_T_gripper_current,
                                                 const RegistrationOptions& registration,
                                                 const ProbeStartOptions& options,
                                                 const std::vector<Pose>& other_draws, FeatureCache* cache);

}  // namespace adpro
