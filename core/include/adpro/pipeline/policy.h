// ADP per request (DESIGN.md §4): validate -> register (task-aware initialization) ->
// encode -> denoise with observation guidance -> actions in world frame. PrepareRequest
// does the per-request work that needs no network (validation, subsampling, registration,
// the guidance's kd-tree, the starting sample); the batcher then encodes prepared requests
// together and steps their DenoiseJobs together; FinishRequest decodes the actions.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "adpro/cloud/cloud_validation.h"
#include "adpro/cloud/point_cloud.h"
#include "adpro/diffusion/chamfer_guidance.h"
#include "adpro/diffusion/noise_schedule.h"
#include "adpro/geometry/pose.h"
#include "adpro/pipeline/inc_registration.h"
#include "adpro/pipeline/denoise_job.h"
#include "adpro/pipeline/probe_start.h"
#include "adpro/pipeline/twin_choice.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/registration/registration.h"
#include "adpro/status.h"

namespace adpro {

struct PolicyOptions {
  // DDPM, 3 steps from INC's start (ADP-3, chosen on validation); start_step is set by INC.
  SamplerOptions sampler{SamplerKind::kDdpm, /*steps=*/3, /*ddim_eta=*/0.0, /*start_step=*/0};
  bool use_inc = true;           // task-aware initialization from the registration
  bool use_og = true;            // observation guidance (Chamfer on Tweedie's estimate)
  bool use_sgc = true;           // spherical Gaussian constraint on the guided step
  GuidanceOptions guidance;      // kPaper / kDsg when use_sgc; kAdditive otherwise
  ChamferOptions chamfer;
  // The defaults below are the policy adpro-server serves, chosen on place-twin's validation
  // split (docs/policy.md, docs/registration.md); deploy/server.yaml states the same values
  // and a test checks that the two and adpro-eval's adp3 agree key by key.
  int inc_start_step = 3;        // M: INC starts from timestep M - 1 (of T); a request asks for at most M steps
  double inc_min_fitness = 0.3;  // below: full-noise start, reported as a fallback
  std::size_t guidance_points = 256;  // gripper points the Chamfer guidance moves (seeded subsample)
  std::uint64_t seed = 1;        // drives subsampling, noise and sampling
  RegistrationOptions registration = TabletopIncRegistration();
  GripperSelfFilter inc_self_filter{/*enabled=*/true};  // drop the gripper's own points before registering
  // With two look-alike objects, a short DDIM probe of the network picks the one the
  // instruction means (twin_choice.h); needs the predictor (PrepareRequest's `predictor`).
  TwinChoiceOptions twin_choice;
  // INC from the probe refined locally, the global registration only when that fits badly
  // (probe_start.h); needs the twin choice's probe.
  ProbeStartOptions inc_probe_start;
  CloudLimits gripper_limits{/*min_points=*/32, /*max_points=*/500'000, /*max_abs_coordinate_m=*/100};
  CloudLimits scene_limits{/*min_points=*/128, /*max_points=*/2'000'000, /*max_abs_coordinate_m=*/100};
  Status Validate(int train_timesteps) const;
};

struct PolicyInput {
  PointCloud gripper;            // world frame, at world_T_gripper_current
  PointCloud scene;              // world frame
  std::vector<float> instruction;
  Pose world_T_gripper_current;
  double gripper_width_m = 0.0;
};

// How INC set a request's start (the bounded reason behind inc_note).
enum class IncOutcome {
  kNotRequested,        // use_inc off: full-noise start
  kUsed,                // the registered pose, noised to the start step
  kLowFitness,          // the registration answered below inc_min_fitness: full-noise start
  kRegistrationFailed,  // the registration gave no answer: full-noise start
};
const char* IncOutcomeName(IncOutcome outcome);  // "not_requested", "used", "low_fitness", "registration_failed"

struct PreparedRequest {
  PointCloud scene_input;        // what the network sees (seeded subsample)
  PointCloud gripper_input;
  std::vector<float> instruction;
  bool registration_ran = false;
  RegistrationResult registration;
  bool inc_used = false;
  IncOutcome inc_outcome = IncOutcome::kNotRequested;
  std::string inc_note;          // why INC was not used, when it was asked for
  SamplerOptions sampler;        // with the start step INC chose
  std::vector<float> x_start;
  std::unique_ptr<ChamferGuidance> guidance;
  GuidanceOptions guidance_options;
  Pose world_T_gripper_current;
  double registration_ms = 0.0;   // the registration and the twin choice's probe
  TwinChoiceReport twin_choice;   // its context, when valid, is this request's encoded observation
};

// The seeded subsamples of a request's clouds that the network sees (config's scene_points
// and gripper_points), as PrepareRequest makes them.
struct NetworkClouds {
  PointCloud scene;
  PointCloud gripper;
};
NetworkClouds SubsampleForNetwork(const PolicyInput& input, const PredictorConfig& config, std::uint64_t seed);

// The noise schedule a model was trained with (its config.json's "schedule").
StatusOr<NoiseSchedule> ScheduleForModel(const PredictorConfig& config);

// The checks PrepareRequest starts with, cheap enough for admission (no registration, no
// subsampling): options, both clouds, the instruction. kInvalidArgument names the field.
Status ValidatePolicyInput(const PolicyInput& input, const PolicyOptions& options, const PredictorConfig& config);

// A registration made once and shared by several requests on the same input (the evaluator
// registers each episode once for all its configurations, with RegisterAndChooseTwin), with
// what its twin choice did: a request that uses INC takes both, the probe's encoding too.
struct PrecomputedRegistration {
  StatusOr<RegistrationResult> result = Internal("not run");
  TwinChoiceReport twin_choice;
};

// kInvalidArgument names the field and the limit ("gripper: ...", "instruction: ...").
// `precomputed`, when given, is used instead of running the registration.
// `predictor`, when given, lets INC choose between look-alike objects (options.twin_choice);
// the server and the evaluator pass it.
StatusOr<PreparedRequest> PrepareRequest(const PolicyInput& input, const PolicyOptions& options,
                                         const PredictorConfig& config, const NoiseSchedule& schedule,
                                         FeatureCache* cache = nullptr,
                                         const PrecomputedRegistration* precomputed = nullptr,
                                         const NoisePredictor* predictor = nullptr);

// PrepareRequest without its ValidatePolicyInput, for callers that validated already (the
// serving engine does at admission). Input that was not validated is undefined behaviour
// for the registration and the predictor.
StatusOr<PreparedRequest> PrepareValidatedRequest(const PolicyInput& input, const PolicyOptions& options,
                                                  const PredictorConfig& config, const NoiseSchedule& schedule,
                                                  FeatureCache* cache = nullptr,
                                                  const PrecomputedRegistration* precomputed = nullptr,
                                                  const NoisePredictor* predictor = nullptr);

// The job for a prepared request once its observation is encoded.
DenoiseJob MakeJob(const PreparedRequest& request, const NoiseSchedule& schedule, EncodedObservation context,
                   std::uint64_t seed);

struct PolicyAction {
  Pose world_T_gripper;
  double gripper_width_m = 0.0;
};

// Decodes a finished job's sample into world-frame actions (one per horizon step).
StatusOr<std::vector<PolicyAction>> FinishRequest(const DenoiseJob& job, const PredictorConfig& config);

}  // namespace adpro
