#include "adpro/pipeline/twin_choice.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "adpro/cloud/kdtree.h"
#include "adpro/geometry/action_normalization.h"
#include "adpro/geometry/vertical_turn.h"
#include "adpro/pipeline/denoise_job.h"
#include "adpro/pipeline/inc_registration.h"
#include "adpro/pipeline/policy.h"
#include "adpro/usable_cpus.h"
#include "elapsed_ms.h"

namespace adpro {
namespace {

using internal::MsSince;

// The scene within crop_radius_m (horizontally) of `center`, less the points within
// exclusion_m of `placed` (the held object where the first answer put it).
PointCloud SearchRegion(const PointCloud& scene, const Eigen::Vector3d& center, const PointCloud& placed,
                        const TwinChoiceOptions& o) {
  const PointKdTree placed_tree(placed);
  const float e2 = static_cast<float>(o.exclusion_m * o.exclusion_m);
  PointCloud out;
  for (const auto& p : SceneNear(scene, center, o.crop_radius_m).points) {
    if (placed_tree.Nearest1Within(p, e2).squared_distance > e2) out.points.push_back(p);
  }
  return out;
}

// The held object as `answer` places it.
PointCloud Placed(const PointCloud& held, const RegistrationResult& answer) {
  return TransformedCloud(held, answer.target_T_source);
}

// The other twin: when the probe's gripper position is far from the registered one, the held
// object registered again on the scene around the probe, less the object it was first
// placed on. The second answer when it fits well enough and lies nearer the probe.
std::optional<RegistrationResult> SearchNearProbe(const PolicyInput& input, const PointCloud& held,
                                                  const RegistrationResult& first, const Pose& probe,
                                                  const RegistrationOptions& registration, const TwinChoiceOptions& o,
                                                  TwinChoiceReport* out) {
  out->probe_distance_m = (RegisteredGripperPose(first, input.world_T_gripper_current).position - probe.position).norm();
  if (out->probe_distance_m <= o.disagreement_m) return std::nullopt;
  const PointCloud region = SearchRegion(input.scene, probe.position, Placed(held, first), o);
  if (region.size() < registration.limits.min_points) return std::nullopt;
  out->searched = true;
  // No cache: the crop is seen once and would only evict entries that repeat, and the held
  // object's features differ from the first search's anyway (the smoothing radius comes
  // from the sparser cloud of the pair, and the crop is not the scene).
  const StatusOr<RegistrationResult> second = RegisterClouds(held, region, registration, nullptr);
  if (!second.ok() || second->fitness < o.min_relative_fitness * first.fitness) return std::nullopt;
  if ((RegisteredGripperPose(*second, input.world_T_gripper_current).position - probe.position).norm() >=
      out->probe_distance_m) {
    return std::nullopt;
  }
  out->switched = true;
  return *second;
}

double RotationDeg(const Pose& a, const Pose& b) { return PoseDistance(a, b).rotation_rad * 180.0 / M_PI; }

// The same object turned: objects stand upright, so the look-alike placements of one object
// are turns about the vertical, and half a turn of a near-symmetric block fits about as well
// as the truth. When the probe's rotation is far from the answer's, two alternatives are
// refined: the answer turned half a turn about the vertical through the placed object, and
// the placement the probe's pose stands for. The one nearest the probe in rotation replaces
// the answer when it fits well enough, agrees with the probe's rotation (within
// turn_disagreement_deg) and stays on the same object (its gripper position within
// disagreement_m of the answer's: a turn about the object moves the gripper by the grasp's
// offset only, while the probe's start, refined on the whole scene, could slide onto
// another object).
std::optional<RegistrationResult> CheckTurn(const PolicyInput& input, const PointCloud& held,
                                            const RegistrationResult& answer, const Pose& probe,
                                            const RegistrationOptions& registration, const PolicyOptions& options,
                                            FeatureCache* cache, TwinChoiceReport* out) {
  const TwinChoiceOptions& o = options.twin_choice;
  const Pose answer_pose = RegisteredGripperPose(answer, input.world_T_gripper_current);
  out->probe_rotation_deg = RotationDeg(answer_pose, probe);
  if (out->probe_rotation_deg <= o.turn_disagreement_deg) return std::nullopt;
  out->turn_checked = true;
  const Eigen::Matrix4d half_turn = TurnAboutVertical(Centroid(Placed(held, answer)), M_PI);
  const std::vector<Eigen::Matrix4d> starts = {half_turn * answer.target_T_source,
                                                (probe * input.world_T_gripper_current.Inverse()).Matrix()};
  // The cache usually still holds both clouds' features from the registration moments
  // before (else RefineRegistration computes them again).
  StatusOr<std::vector<StatusOr<RegistrationResult>>> refined =
      RefineRegistration(held, input.scene, registration, starts, cache);
  if (!refined.ok()) return std::nullopt;
  std::optional<RegistrationResult> best;
  double best_deg = o.turn_disagreement_deg;
  for (StatusOr<RegistrationResult>& r : *refined) {
    if (!r.ok() || r->fitness < o.turn_min_relative_fitness * answer.fitness || r->fitness < options.inc_min_fitness) {
      continue;
    }
    const Pose pose = RegisteredGripperPose(*r, input.world_T_gripper_current);
    if ((pose.position - answer_pose.position).norm() > o.disagreement_m) continue;
    const double deg = RotationDeg(pose, probe);
    if (deg < best_deg) {
      best_deg = deg;
      best = *std::move(r);
    }
  }
  if (best) out->turned = true;
  return best;
}

// One noise draw of the probe: its place in the probe's batch (0: the probe itself) and the
// placement it stands for.
struct ProbeDraw {
  int index = 0;
  Pose pose;
};

// The probe: the request's observation encoded (kept in out->context for the denoising),
// then probe_steps DDIM steps from pure noise seeded by options.seed, for `draws` noise
// draws in one batch (extra draws cost little beside the encode and the first). Returns the
// placement each draw's last horizon step stands for, the first draw's first: that one is
// the probe. Empty when the network fails or the first draw's rotation is degenerate; a
// later draw with a degenerate rotation is left out.
std::vector<ProbeDraw> RunProbe(const PolicyInput& input, const PolicyOptions& options,
                                const NoisePredictor& predictor, const NoiseSchedule& schedule,
                                const PointCloud& scene_input, const PointCloud& gripper_input, int draws,
                                TwinChoiceReport* out) {
  const auto start = std::chrono::steady_clock::now();
  // The registration's thread count (which the server sizes by the registrations in flight)
  // is what this request may use now: the encode splits over it.
  const int threads = options.registration.features.threads > 0 ? options.registration.features.threads
                                                                 : UsableCpuCount();
  auto contexts =
      predictor.Encode({{&scene_input, &gripper_input, &input.instruction, &input.world_T_gripper_current}}, threads);
  if (!contexts.ok()) return {};
  out->context = (*contexts)[0];
  const PredictorConfig& config = predictor.config();
  std::mt19937_64 rng(options.seed ^ 0xC2B2AE3D27D4EB4Full);
  const SamplerOptions ddim{SamplerKind::kDdim, options.twin_choice.probe_steps, /*ddim_eta=*/0.0, /*start_step=*/0};
  std::vector<DenoiseJob> jobs;
  jobs.reserve(static_cast<std::size_t>(draws));
  for (int d = 0; d < draws; ++d) {
    jobs.emplace_back(&schedule, ddim, out->context,
                      GaussianNoise(static_cast<std::size_t>(config.horizon * config.action_dim), rng), options.seed);
  }
  std::vector<DenoiseJob*> batch;
  for (DenoiseJob& job : jobs) batch.push_back(&job);
  const Status ran = RunToCompletion(predictor, std::move(batch));
  out->probe_ms = MsSince(start);
  if (!ran.ok()) return {};
  std::vector<ProbeDraw> placed;
  for (std::size_t d = 0; d < jobs.size(); ++d) {
    const auto pose =
        PoseFromAction(config.workspace, jobs[d].sample().data() + (config.horizon - 1) * config.action_dim);
    if (!pose.ok() && d == 0) return {};
    if (pose.ok()) placed.push_back({static_cast<int>(d), *pose});
  }
  out->probed = true;
  out->probe = placed.front().pose;
  return placed;
}

}  // namespace

const char* TwinChoiceOutcomeName(TwinChoiceOutcome outcome) {
  switch (outcome) {
    case TwinChoiceOutcome::kAgreed: return "agreed";
    case TwinChoiceOutcome::kKept: return "kept";
    case TwinChoiceOutcome::kSwitched: return "switched";
    case TwinChoiceOutcome::kTurned: return "turned";
    case TwinChoiceOutcome::kProbeRefined: return "probe_refined";
    case TwinChoiceOutcome::kNotProbed: break;
  }
  return "not_probed";
}

Status TwinChoiceOptions::Validate() const {
  if (probe_steps < 1 || probe_steps > 100) return InvalidArgument("twin_choice.probe_steps must be in [1, 100]");
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(disagreement_m)) return InvalidArgument("twin_choice.disagreement_m must be finite and > 0");
  if (!positive(crop_radius_m)) return InvalidArgument("twin_choice.crop_radius_m must be finite and > 0");
  if (!(std::isfinite(exclusion_m) && exclusion_m >= 0.0)) {
    return InvalidArgument("twin_choice.exclusion_m must be finite and >= 0");
  }
  if (!(min_relative_fitness >= 0.0 && min_relative_fitness <= 2.0)) {
    return InvalidArgument("twin_choice.min_relative_fitness must be in [0, 2]");
  }
  if (!(turn_disagreement_deg >= 0.0 && turn_disagreement_deg <= 180.0)) {
    return InvalidArgument("twin_choice.turn_disagreement_deg must be in [0, 180]");
  }
  if (!(turn_min_relative_fitness >= 0.0 && turn_min_relative_fitness <= 2.0)) {
    return InvalidArgument("twin_choice.turn_min_relative_fitness must be in [0, 2]");
  }
  return Status::Ok();
}

StatusOr<RegistrationResult> RegisterAndChooseTwin(const PolicyInput& input, const PolicyOptions& options,
                                                   const NoisePredictor& predictor, const NoiseSchedule& schedule,
                                                   const PointCloud& scene_input, const PointCloud& gripper_input,
                                                   FeatureCache* cache, TwinChoiceReport* report) {
  TwinChoiceReport local;
  TwinChoiceReport& out = report != nullptr ? *report : local;
  out = TwinChoiceReport{};
  const TwinChoiceOptions& o = options.twin_choice;
  const PointCloud held =
      HeldObjectPoints(input.gripper, input.world_T_gripper_current, input.gripper_width_m, options.inc_self_filter);
  RegistrationOptions registration = options.registration;
  registration.seed = options.seed;
  const ProbeStartOptions& ps = options.inc_probe_start;
  // Too few held points for any registration: RegisterForInc below says so.
  const bool probe_start = o.enabled && ps.enabled && held.size() >= registration.limits.min_points;
  std::optional<Pose> guess;
  std::optional<RegistrationResult> best_local;  // the best-fitting local answer not taken
  const auto keep_best_local = [&best_local](RegistrationResult&& r) {
    if (!best_local || r.fitness > best_local->fitness) best_local = std::move(r);
  };
  std::vector<ProbeDraw> probe_draws;  // the probe first
  if (probe_start) {
    probe_draws = RunProbe(input, options, predictor, schedule, scene_input, gripper_input, ps.draws, &out);
    if (!probe_draws.empty()) guess = probe_draws.front().pose;
    if (guess) {
      std::vector<Pose> other_draws;
      for (std::size_t d = 1; d < probe_draws.size(); ++d) other_draws.push_back(probe_draws[d].pose);
      const PointCloud crop = ProbePlacementCrop(held, input.scene, *guess, input.world_T_gripper_current, ps);
      // Only when a confirmation may follow: this request's own features of the crop and the
      // held object, for it to reuse (else the cache's hashing would be work for nothing).
      std::optional<FeatureCache> placement_features;
      if (ps.confirm_below_fitness > 0.0) placement_features.emplace(FeatureCacheOptions{/*max_entries=*/2});
      FeatureCache* const cache_for_confirmation = placement_features ? &*placement_features : nullptr;
      const auto placement_begin = std::chrono::steady_clock::now();
      StatusOr<RegistrationResult> refined = RefineFromProbe(held, crop, *guess, input.world_T_gripper_current,
                                                             registration, ps, cache_for_confirmation);
      out.placement_ms = MsSince(placement_begin);
      if (refined.ok()) out.probe_start_fitness = refined->fitness;
      if (refined.ok() && refined->fitness >= ps.min_fitness &&
          refined->fitness >= options.inc_min_fitness) {
        out.probe_refined = true;
        if (refined->fitness >= ps.confirm_below_fitness) return refined;
        out.probe_confirmed = true;
        StatusOr<ProbeTurnsResult> confirmed =
            ConfirmProbePlacement(held, crop, *refined, input.world_T_gripper_current, registration, ps, other_draws,
                                  cache_for_confirmation);
        if (!confirmed.ok()) return refined;
        out.probe_turned = confirmed->turn != 0;
        out.probe_draw = probe_draws[static_cast<std::size_t>(confirmed->draw)].index;
        return std::move(confirmed->refined);
      }
      if (refined.ok()) keep_best_local(std::move(*refined));
      if (ps.turns > 0 || !other_draws.empty()) {
        const auto turns_begin = std::chrono::steady_clock::now();
        StatusOr<ProbeTurnsResult> turns = RefineFromProbeTurns(held, input.scene, *guess, input.world_T_gripper_current,
                                                                registration, ps, other_draws);
        out.turns_ms = MsSince(turns_begin);
        if (turns.ok()) out.probe_turns_fitness = turns->refined.fitness;
        // The probe's own placement may win here, on the larger crop and at the lower
        // threshold that validation chose for this comparison (docs/registration.md).
        if (turns.ok() && turns->refined.fitness >= ps.turn_min_fitness &&
            turns->refined.fitness >= options.inc_min_fitness) {
          out.probe_refined = true;
          out.probe_turned = turns->turn != 0;
          out.probe_draw = probe_draws[static_cast<std::size_t>(turns->draw)].index;
          return std::move(turns->refined);
        }
        if (turns.ok()) keep_best_local(std::move(turns->refined));
      }
    }
  }
  // The probe did not fit on its own crops: the better local answer refined on the search's
  // crop first (no descriptors, no matching), then the registration on that crop, each kept
  // when it fits well enough to start from; the whole scene only otherwise.
  StatusOr<RegistrationResult> first = Internal("not run");
  if (guess && ps.search_radius_m > 0.0) {
    const PointCloud near = SceneNear(input.scene, guess->position, ps.search_radius_m);
    if (near.size() >= kProbeCropMinPoints) {
      if (best_local && ps.search_crop_refine_min_fitness > 0.0) {
        const auto search_crop_begin = std::chrono::steady_clock::now();
        StatusOr<RegistrationResult> again = RefineOnSearchCrop(held, near, best_local->target_T_source, registration);
        out.search_crop_ms = MsSince(search_crop_begin);
        if (again.ok()) out.search_crop_refine_fitness = again->fitness;
        if (again.ok() && again->fitness >= std::max(ps.search_crop_refine_min_fitness, options.inc_min_fitness)) {
          first = std::move(again);
          out.search_crop_refined = out.near_probe_kept = true;
        }
      }
      if (!out.search_crop_refined) {
        out.searched_near_probe = true;
        StatusOr<RegistrationResult> near_answer = RegisterClouds(held, near, registration, nullptr);
        if (near_answer.ok() && near_answer->fitness >= std::max(ps.search_min_fitness, options.inc_min_fitness)) {
          first = std::move(near_answer);
          out.near_probe_kept = true;
        }
      }
    }
  }
  if (!out.near_probe_kept) first = RegisterForInc(input, options, cache);
  if (!o.enabled || !first.ok() || first->fitness < options.inc_min_fitness) return first;
  // A probe that ran and failed would fail again (it is deterministic): it runs once.
  if (!probe_start) {
    probe_draws = RunProbe(input, options, predictor, schedule, scene_input, gripper_input, /*draws=*/1, &out);
    if (!probe_draws.empty()) guess = probe_draws.front().pose;
  }
  if (!guess) return first;
  out.compared = true;

  RegistrationResult answer = *first;
  if (std::optional<RegistrationResult> twin = SearchNearProbe(input, held, *first, *guess, registration, o, &out)) {
    answer = *std::move(twin);
  }
  if (o.turns) {
    if (std::optional<RegistrationResult> turned =
            CheckTurn(input, held, answer, *guess, registration, options, cache, &out)) {
      answer = *std::move(turned);
    }
  }
  return answer;
}

}  // namespace adpro
