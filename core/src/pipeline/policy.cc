#include "adpro/pipeline/policy.h"

#include <chrono>
#include <cmath>

#include "adpro/cloud/subsample.h"
#include "adpro/geometry/action_normalization.h"
#include "adpro/geometry/interpolation.h"
#include "elapsed_ms.h"

namespace adpro {

StatusOr<NoiseSchedule> ScheduleForModel(const PredictorConfig& config) {
  auto kind = ParseBetaSchedule(config.schedule.beta_schedule);
  if (!kind.ok()) return kind.status();
  NoiseScheduleOptions options;
  options.num_train_timesteps = config.schedule.num_train_timesteps;
  options.beta_schedule = *kind;
  options.beta_start = config.schedule.beta_start;
  options.beta_end = config.schedule.beta_end;
  options.clip_sample = config.schedule.clip_sample;
  return NoiseSchedule::Create(options);
}

Status PolicyOptions::Validate(int train_timesteps) const {
  if (Status s = sampler.Validate(train_timesteps); !s.ok()) return s;
  if (use_inc && (inc_start_step < 1 || inc_start_step > train_timesteps)) {
    return InvalidArgument("inc_start_step must be in [1, " + std::to_string(train_timesteps) + "]");
  }
  if (use_inc && sampler.steps > inc_start_step) {
    return InvalidArgument("num_steps (" + std::to_string(sampler.steps) + ") must not exceed inc_start_step (" +
                           std::to_string(inc_start_step) + ") with INC");
  }
  if (!(inc_min_fitness >= 0.0 && inc_min_fitness <= 1.0)) return InvalidArgument("inc_min_fitness must be in [0, 1]");
  if (Status s = guidance.Validate(); !s.ok()) return s;
  if (Status s = inc_self_filter.Validate(); !s.ok()) return s;
  if (Status s = twin_choice.Validate(); !s.ok()) return s;
  if (Status s = inc_probe_start.Validate(); !s.ok()) return s;
  return registration.Validate();
}

Status ValidatePolicyInput(const PolicyInput& input, const PolicyOptions& options, const PredictorConfig& config) {
  if (Status s = options.Validate(config.schedule.num_train_timesteps); !s.ok()) return s;
  if (Status s = ValidateCloud(input.gripper, options.gripper_limits, "gripper_cloud"); !s.ok()) return s;
  if (Status s = ValidateCloud(input.scene, options.scene_limits, "scene_cloud"); !s.ok()) return s;
  if (static_cast<int>(input.instruction.size()) != config.instruction_dim) {
    return InvalidArgument("instruction_embedding: " + std::to_string(input.instruction.size()) + " values, the model needs " +
                           std::to_string(config.instruction_dim));
  }
  for (const float v : input.instruction) {
    if (!std::isfinite(v)) return InvalidArgument("instruction_embedding: holds a non-finite value");
  }
  const auto need = [](int groups, int size) { return static_cast<std::size_t>(std::max(groups, size)); };
  if (input.gripper.size() < need(config.gripper_groups, config.gripper_group_size)) {
    return InvalidArgument("gripper_cloud: " + std::to_string(input.gripper.size()) + " points, the model needs >= " +
                           std::to_string(need(config.gripper_groups, config.gripper_group_size)));
  }
  if (input.scene.size() < need(config.scene_groups, config.scene_group_size)) {
    return InvalidArgument("scene_cloud: " + std::to_string(input.scene.size()) + " points, the model needs >= " +
                           std::to_string(need(config.scene_groups, config.scene_group_size)));
  }
  return Status::Ok();
}

const char* IncOutcomeName(IncOutcome outcome) {
  switch (outcome) {
    case IncOutcome::kUsed: return "used";
    case IncOutcome::kLowFitness: return "low_fitness";
    case IncOutcome::kRegistrationFailed: return "registration_failed";
    case IncOutcome::kNotRequested: break;
  }
  return "not_requested";
}

NetworkClouds SubsampleForNetwork(const PolicyInput& input, const PredictorConfig& config, std::uint64_t seed) {
  return {RandomSubsample(input.scene, static_cast<std::size_t>(config.scene_points), seed * 2 + 1),
          RandomSubsample(input.gripper, static_cast<std::size_t>(config.gripper_points), seed * 2 + 2)};
}

StatusOr<PreparedRequest> PrepareRequest(const PolicyInput& input, const PolicyOptions& options,
                                         const PredictorConfig& config, const NoiseSchedule& schedule,
                                         FeatureCache* cache, const PrecomputedRegistration* precomputed,
                                         const NoisePredictor* predictor) {
  if (Status s = ValidatePolicyInput(input, options, config); !s.ok()) return s;
  return PrepareValidatedRequest(input, options, config, schedule, cache, precomputed, predictor);
}

StatusOr<PreparedRequest> PrepareValidatedRequest(const PolicyInput& input, const PolicyOptions& options,
                                                  const PredictorConfig& config, const NoiseSchedule& schedule,
                                                  FeatureCache* cache,
                                                  const PrecomputedRegistration* precomputed,
                                                  const NoisePredictor* predictor) {
  PreparedRequest out;
  out.world_T_gripper_current = input.world_T_gripper_current;
  out.instruction = input.instruction;
  NetworkClouds clouds = SubsampleForNetwork(input, config, options.seed);
  out.scene_input = std::move(clouds.scene);
  out.gripper_input = std::move(clouds.gripper);
  out.sampler = options.sampler;
  out.sampler.start_step = 0;
  std::mt19937_64 rng(options.seed ^ 0x9E3779B97F4A7C15ull);
  const std::size_t dim = static_cast<std::size_t>(config.horizon * config.action_dim);
  std::vector<float> noise = GaussianNoise(dim, rng);
  out.x_start = noise;

  if (options.use_inc) {
    const auto start = std::chrono::steady_clock::now();
    const StatusOr<RegistrationResult> result =
        precomputed != nullptr ? precomputed->result
        : predictor != nullptr ? RegisterAndChooseTwin(input, options, *predictor, schedule, out.scene_input,
                                                       out.gripper_input, cache, &out.twin_choice)
                               : RegisterForInc(input, options, cache);
    out.registration_ms = internal::MsSince(start);
    if (precomputed != nullptr) out.twin_choice = precomputed->twin_choice;
    if (!result.ok()) {
      out.inc_outcome = IncOutcome::kRegistrationFailed;
      out.inc_note = "registration failed (" + result.status().message() + "): full-noise start";
    } else {
      out.registration_ran = true;
      out.registration = *result;
      if (result->fitness < options.inc_min_fitness) {
        out.inc_outcome = IncOutcome::kLowFitness;
        out.inc_note = "registration fitness " + std::to_string(result->fitness) + " below " +
                       std::to_string(options.inc_min_fitness) + ": full-noise start";
      } else {
        const Pose target = RegisteredGripperPose(*result, input.world_T_gripper_current);
        std::vector<float> a_init(dim);
        for (int i = 0; i < config.horizon; ++i) {
          // A horizon > 1 follows the geodesic from the current pose to the registered one.
          const double s = static_cast<double>(i + 1) / config.horizon;
          const auto action = ActionFromPose(config.workspace, InterpolatePose(input.world_T_gripper_current, target, s));
          std::copy(action.begin(), action.end(), a_init.begin() + static_cast<std::ptrdiff_t>(i * kActionDim));
        }
        out.sampler.start_step = options.inc_start_step;
        const int first_t = SamplerTimesteps(schedule.steps(), out.sampler).front();
        out.x_start = schedule.AddNoise(a_init, noise, first_t);
        out.inc_used = true;
        out.inc_outcome = IncOutcome::kUsed;
        if (out.twin_choice.probe_refined) {
          out.inc_note = std::string("probe start: ") +
                         (out.twin_choice.probe_draw > 0 ? "another noise draw of the model's probe, its placement, "
                                                         : "the model's probe placement, ") +
                         (out.twin_choice.probe_turned ? "turned about the vertical and " : "") +
                         "refined on the scene around it, is the start (no global registration)";
        }
        if (out.twin_choice.search_crop_refined) {
          out.inc_note = "probe start: the model's probe placement (or its best turn about the vertical, or another "
                         "noise draw's placement), "
                         "refined on the scene within the search radius of the probe, is the start (no global "
                         "registration)";
        }
        if (out.twin_choice.switched) {
          out.inc_note = "twin choice: the model's probe disagreed with the first registration; the one "
                         "registered again near the probe is used";
        }
        if (out.twin_choice.turned) {
          out.inc_note += std::string(out.inc_note.empty() ? "" : "; ") +
                          "turn choice: the model's probe disagreed with the registered rotation; the answer "
                          "refined from the half-turned one or from the probe's pose is used";
        }
      }
    }
  }
  if (options.use_og) {
    // With the self-filter on, the guidance moves the held object only: the fingers and palm
    // lie on nothing in the scene, and their Chamfer terms would pull off the placement.
    PointCloud moved = HeldObjectPoints(input.gripper, input.world_T_gripper_current, input.gripper_width_m,
                                        options.inc_self_filter);
    if (moved.size() < 3) moved = input.gripper;
    out.guidance = std::make_unique<ChamferGuidance>(
        RandomSubsample(moved, options.guidance_points, options.seed * 2 + 3), input.world_T_gripper_current,
        input.scene, config.workspace, options.chamfer);
    out.guidance_options = options.guidance;
    if (!options.use_sgc) out.guidance_options.step = GuidanceStep::kAdditive;
    else if (out.guidance_options.step == GuidanceStep::kAdditive) out.guidance_options.step = GuidanceStep::kDsg;
  }
  return out;
}

DenoiseJob MakeJob(const PreparedRequest& request, const NoiseSchedule& schedule, EncodedObservation context,
                   std::uint64_t seed) {
  DenoiseJob job(&schedule, request.sampler, std::move(context), request.x_start, seed);
  if (request.guidance) job.SetGuidance(request.guidance.get(), request.guidance_options);
  return job;
}

StatusOr<std::vector<PolicyAction>> FinishRequest(const DenoiseJob& job, const PredictorConfig& config) {
  std::vector<PolicyAction> actions;
  for (int i = 0; i < config.horizon; ++i) {
    auto pose = PoseFromAction(config.workspace, job.sample().data() + i * config.action_dim);
    if (!pose.ok()) return Status(StatusCode::kInternal, "the denoised rotation is degenerate: " + pose.status().message());
    PolicyAction action;
    action.world_T_gripper = *pose;
    const std::size_t w = static_cast<std::size_t>(i);
    action.gripper_width_m = w < job.width().size() ? job.width()[w] * config.width_scale_m : 0.0;
    actions.push_back(action);
  }
  return actions;
}

}  // namespace adpro
