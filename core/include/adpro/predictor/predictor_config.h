// A predictor's config.json (written by train/train.py): the architecture's sizes, the
// action workspace, the noise schedule. Parsing checks every field and names the one that
// is missing or out of range; the tensor shapes a model must have follow from it.
#pragma once
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "adpro/geometry/action_normalization.h"
#include "adpro/geometry/pose.h"
#include "adpro/status.h"

namespace adpro {

struct ScheduleConfig {
  int num_train_timesteps = 100;
  std::string beta_schedule = "squaredcos_cap_v2";  // linear | scaled_linear | squaredcos_cap_v2
  double beta_start = 1e-4;
  double beta_end = 0.02;
  bool clip_sample = true;
  std::string prediction_type = "epsilon";
  std::string variance_type = "fixed_small";
};

struct PredictorConfig {
  std::string architecture = "adp-reference-v1";
  int scene_points = 1024;   // points the model was trained on (the pipeline subsamples to it)
  int gripper_points = 256;
  int scene_groups = 32;     // group centers per cloud (its first points)
  int scene_group_size = 128;  // nearest neighbours per scene group
  int gripper_groups = 8;
  int gripper_group_size = 64;
  double local_scale = 10.0; // local offsets are scaled by this before the point MLP
  int dim = 128;             // token width C
  int heads = 4;
  int ffn_dim = 256;
  int context_layers = 2;
  int step_layers = 3;
  int point_hidden = 32;
  int point_dim = 64;
  int instruction_dim = 512;
  int horizon = 1;           // actions per trajectory
  int action_dim = 9;        // normalized position (3) + 6-D rotation (6)
  double width_scale_m = 0.2;  // the width head predicts width / width_scale_m
  // The network reads the gripper's pose now (world_T_gripper, encoded as an action),
  // added to the instruction token: tensor proprio_token (dim x action_dim). Optional in
  // config.json (absent: false).
  bool proprioception = false;
  // Absent (the default): the network reads the gripper cloud as given, in the world frame.
  // Set: it reads it in the gripper's own frame (Observation::gripper_pose), moved to this
  // world position with the world's axes, so that the fingers never move
  // and the held object's turn in them is the only turn that cloud shows. Optional in
  // config.json (absent or null: world frame).
  std::optional<Vector3> gripper_frame_origin_m;
  WorkspaceBounds workspace;
  ScheduleConfig schedule;
  std::string json;          // the file's text, as loaded (for replies and logs)

  int ContextTokens() const { return scene_groups + gripper_groups + 1; }
  // Every tensor the model needs, with its shape, in PyTorch's state_dict names.
  std::map<std::string, std::vector<std::int64_t>> ExpectedTensors() const;
};

// `label` (usually the file's path) prefixes every message.
StatusOr<PredictorConfig> ParsePredictorConfig(const std::string& json_text, const std::string& label);
StatusOr<PredictorConfig> ReadPredictorConfig(const std::string& path);

}  // namespace adpro
