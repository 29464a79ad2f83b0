// The place-twin task (DESIGN.md §6): a seeded tabletop episode generator. One source of
// truth for training (train/ reads what adpro-task writes) and for evaluation (tools/).
//
// An episode: a table (the plane z = 0 of the world frame, the robot at the origin facing
// +x) with resting objects from ShapeLibrary(); the gripper holds an object whose twin (or,
// with copies = 2, one of two twins) stands on the table; the instruction says which. The
// ground-truth action is the gripper pose that lays the held object exactly onto the
// instructed twin:  world_T_gripper_target = world_T_twin * inverse(gripper_T_object).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/action_normalization.h"
#include "adpro/geometry/pose.h"
#include "adpro/status.h"
#include "adpro/task/instruction.h"

namespace adpro::task {

struct PlaceTwinOptions {
  int copies = 1;                 // twins of the held object on the table: 1 or 2
  int min_objects = 3;            // objects on the table, twins included
  int max_objects = 5;
  double object_density_per_m2 = 35000;  // surface samples on objects and gripper
  double table_density_per_m2 = 2500;    // the table is sparser: it carries no information
  double sensor_noise_m = 0.001;         // per-axis Gaussian noise on every point
  double paraphrase_noise = 0.1;         // see ParaphraseEmbedding
  double grasp_yaw_jitter_rad = 0.26;    // held object's yaw in the fingers, +-
  double grasp_offset_jitter_m = 0.005;  // held object's offset in the fingers, +-
  double max_gripper_tilt_rad = 0.35;    // current gripper pose: tilt from vertical
  double min_selector_gap_m = 0.08;      // copies = 2: the two twins differ this much in
                                         // the instructed criterion
  Status Validate() const;
};

// The table area objects rest on (world frame, meters) and the action workspace the
// model's position normalization uses (it holds every target gripper position).
struct TableArea {
  double min_x = 0.30, max_x = 0.70, min_y = -0.25, max_y = 0.25;
};
TableArea PlaceTwinTable();
WorkspaceBounds PlaceTwinWorkspace();

struct PlacedObject {
  int shape_index = 0;  // into ShapeLibrary()
  Pose world_T_object;
};

struct Episode {
  std::uint64_t seed = 0;
  int copies = 1;
  int held_shape = 0;              // index into ShapeLibrary()
  std::vector<PlacedObject> objects;
  int target_object = 0;           // index into objects: the instructed twin
  TwinSelector selector = TwinSelector::kOnly;
  std::string instruction_text;
  std::vector<float> instruction;  // kInstructionDim floats, unit length

  PointCloud scene;    // world frame: table + objects, with sensor noise
  PointCloud gripper;  // world frame: fingers, palm and held object at the current pose
  Pose world_T_gripper_current;
  double gripper_width_current_m = 0;
  Pose gripper_T_object;           // the grasp: where the held object sits in the fingers

  // Ground truth.
  Pose world_T_gripper_target;
  double gripper_width_target_m = 0;  // the opening that releases the object
};

// The same (options, seed) gives the same episode on every platform.
StatusOr<Episode> GeneratePlaceTwin(const PlaceTwinOptions& options, std::uint64_t seed);

// Seed ranges of the splits; they never overlap. An episode's seed is begin + index.
enum class Split { kTrain, kValidation, kTest };
struct SeedRange {
  std::uint64_t begin = 0;
  std::uint64_t end = 0;  // exclusive
};
SeedRange SplitSeeds(Split split);
StatusOr<Split> ParseSplit(const std::string& name);  // "train", "validation", "test"
const char* SplitName(Split split);

// The held object's points (noise-free, base included) in world frame when the gripper is
// at `world_T_gripper`, and the instructed twin's points (noise-free) in world frame.
PointCloud HeldObjectAt(const Episode& episode, const Pose& world_T_gripper,
                        std::uint64_t sample_seed = 1);
PointCloud TargetTwin(const Episode& episode, std::uint64_t sample_seed = 2);

// Symmetric Chamfer distance as the root of the mean squared nearest-neighbour distance
// in both directions (meters): how well the held object lies on the twin.
double ChamferRms(const PointCloud& a, const PointCloud& b);

// Success criterion of DESIGN.md §6.
struct PlacementCriteria {
  double max_position_error_m = 0.01;
  double max_rotation_error_rad = 0.17453292519943295;  // 10 degrees
};
struct PlacementResult {
  double position_error_m = 0;
  double rotation_error_rad = 0;
  bool success = false;
};
PlacementResult EvaluatePlacement(const Episode& episode, const Pose& world_T_gripper,
                                  const PlacementCriteria& criteria = {});

}  // namespace adpro::task
