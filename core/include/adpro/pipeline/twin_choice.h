// The model's choice between look-alike placements. Registration matches shape, not the
// instruction: with two copies of the held object in the scene it lands on either. The
// network reads the instruction, and a few DDIM steps from pure noise (an encode and ten
// steps, a small part of a registration's cost) put the gripper near the instructed object
// more often than not, though not precisely. So when that probe is far from the registered
// placement, the held object is registered again on the scene around the probe, the object
// it was first placed on removed, and the second answer replaces the first when it fits
// about as well and lies nearer the probe. The same holds for one object turned: a
// near-symmetric block half a turn about the vertical fits about as well as the truth, and
// the probe's rotation tells them apart (docs/policy.md, "Choosing the instructed turn").
#pragma once

#include "adpro/cloud/point_cloud.h"
#include "adpro/diffusion/noise_schedule.h"
#include "adpro/geometry/pose.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/registration/registration.h"
#include "adpro/status.h"

namespace adpro {

struct PolicyInput;
struct PolicyOptions;

struct TwinChoiceOptions {
  bool enabled = true;
  int probe_steps = 3;                // DDIM steps of the probe, from pure noise
  double disagreement_m = 0.04;       // probe's gripper position this far from the registered one: search again
  double crop_radius_m = 0.14;        // the second search sees the scene within this (horizontally) of the probe
  double exclusion_m = 0.01;          // ... less the points this near the held object as first placed
  double min_relative_fitness = 0.8;  // the second answer's fitness must reach this x the first's
  // Also choose between the answer and the object turned. Off by default: the probe start
  // (probe_start.h) tries the probe's turns before any registration, and with it this check
  // changed no answer on validation; it is for policies with the probe start off.
  bool turns = false;
  double turn_disagreement_deg = 120.0;     // probe's rotation this far from the answer's: try the turned ones
  double turn_min_relative_fitness = 0.9;   // a turned answer's fitness must reach this x the answer's

  Status Validate() const;
};

// How a request's choice ended: no choice (off, or no answer good enough to start from, even
// if the probe ran first for the probe start),
// the probe agreed with the registration, it disagreed and the first answer was kept, the
// other twin's answer was taken, a turned answer was (after either of the others), or the
// probe's placement refined locally was INC's start (probe_start.h: no global registration).
enum class TwinChoiceOutcome { kNotProbed, kAgreed, kKept, kSwitched, kTurned, kProbeRefined };
// "not_probed", "agreed", "kept", "switched", "turned", "probe_refined"
const char* TwinChoiceOutcomeName(TwinChoiceOutcome outcome);

// What the choice did, for the reply's notes, the metrics and the evaluator.
struct TwinChoiceReport {
  bool probed = false;      // the probe ran
  bool compared = false;    // it was compared with a registration answer good enough to start from
  bool searched = false;    // it disagreed, and the second registration ran
  bool switched = false;    // the second answer is the one returned
  bool turn_checked = false;  // the probe's rotation disagreed, and the turned answers were refined
  bool turned = false;        // one of them is the one returned
  bool probe_refined = false; // the probe's placement, refined locally, is the answer (no global registration)
  bool probe_turned = false;  // ... and it was one of its turns (ProbeStartOptions::turns), not the placement itself
  int probe_draw = 0;         // ... and which of the probe's draws (0 the probe itself; ProbeStartOptions::draws)
  bool probe_confirmed = false;  // ... taken below ProbeStartOptions::confirm_below_fitness: its alternatives were screened
  bool searched_near_probe = false;  // it did not fit, and the registration searched near the probe first
  bool near_probe_kept = false;      // ... and that answer was kept (the whole scene was not searched)
  bool search_crop_refined = false;  // the kept answer near the probe is the local one refined on the search's crop (no search)
  double search_crop_refine_fitness = -1.0;  // that refinement's fitness, also when not taken (< 0: not run)
  double probe_distance_m = 0.0;   // probe to the first answer's gripper position
  double probe_rotation_deg = 0.0; // probe to the (possibly switched) answer's gripper rotation (0 with turns off)
  double probe_ms = 0.0;           // the probe's encode and steps, all its draws (also when they failed)
  Pose probe;                      // the probe's gripper pose (when probed)
  double probe_start_fitness = -1.0;  // the probe's placement refined locally: its fitness, also when not taken (< 0: not refined)
  double probe_turns_fitness = -1.0;  // the best of its turns and other draws (< 0: not tried)
  // Wall time of each local step of the probe start (0: not run): where a request's time went.
  double placement_ms = 0.0;     // the probe's placement refined on its crop
  double turns_ms = 0.0;         // its turns and the other draws screened, the best refined
  double search_crop_ms = 0.0;   // the better local answer refined on the search's crop
  EncodedObservation context;      // the request's observation, encoded for the probe (reusable)

  TwinChoiceOutcome outcome() const {
    return probe_refined ? TwinChoiceOutcome::kProbeRefined
           : turned   ? TwinChoiceOutcome::kTurned
           : switched ? TwinChoiceOutcome::kSwitched
           : searched || turn_checked ? TwinChoiceOutcome::kKept
           : compared ? TwinChoiceOutcome::kAgreed
                      : TwinChoiceOutcome::kNotProbed;
  }
};

// RegisterForInc, then the choice above when options.twin_choice.enabled and the first
// answer reaches options.inc_min_fitness. With options.inc_probe_start on as well, the probe
// runs first, and its placement refined locally is the answer when it fits well enough,
// or, failing that, the best of it, its turns about the vertical and the probe's other
// draws' placements (probe_start.h);
// otherwise the better of those refined on the scene near the probe, then the registration
// near the probe, then, if neither fits, on the whole scene, and the choice above follows
// any of these three. `scene_input` and
// `gripper_input` are what the network sees (PrepareRequest's subsamples). The probe's
// noise is seeded by options.seed.
StatusOr<RegistrationResult> RegisterAndChooseTwin(const PolicyInput& input, const PolicyOptions& options,
                                                   const NoisePredictor& predictor, const NoiseSchedule& schedule,
                                                   const PointCloud& scene_input, const PointCloud& gripper_input,
                                                   FeatureCache* cache, TwinChoiceReport* report);

}  // namespace adpro
