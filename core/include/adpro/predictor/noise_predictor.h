// The learned noise predictor eps_theta, natively in Eigen (the PyTorch reference is
// train/adp/model.py; the parity test holds the two to 1e-4).
//
//   Encode(observations)  once per request: scene + gripper clouds and the instruction ->
//                         context (tokens, and each step layer's keys and values);
//   Step(batch)           once per denoising step: (context, a_t, t) -> eps and gripper
//                         width, for many requests in one pass (one matrix product per
//                         layer for the whole batch).
//
// This library is compiled for the host's SIMD and must not include PCL (FASTDDS.md). What
// crosses its boundary is std::vector<float>, PointCloud (unaligned 12-byte points) and the
// opaque EncodedObservation, whose Eigen storage is allocated and freed only in here.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "adpro/cloud/point_cloud.h"
#include "adpro/predictor/predictor_config.h"
#include "adpro/status.h"
#include "adpro/tensor/safetensors.h"

namespace adpro {

namespace predictor_internal {
struct ContextData;
struct Weights;
}  // namespace predictor_internal

// One request's observation, world frame, meters. The predictor accepts any point count
// >= the groups and group size; the pipeline hands it a seeded random subsample of the
// config's scene_points and gripper_points (the counts it was trained on). The first
// points of each cloud become the group centers, so the order must be random.
struct Observation {
  const PointCloud* scene = nullptr;
  const PointCloud* gripper = nullptr;
  const std::vector<float>* instruction = nullptr;  // instruction_dim floats
  // world_T_gripper when the clouds were taken: read by a model with proprioception or
  // gripper_frame_origin_m (its config says so), which refuses an observation without it;
  // others ignore it.
  const Pose* gripper_pose = nullptr;
};

class EncodedObservation {
 public:
  EncodedObservation() = default;
  bool valid() const { return data_ != nullptr; }
  // Context tokens after the final norm, row-major (tokens x dim): for tests and tools.
  std::vector<float> Tokens() const;

 private:
  friend class NoisePredictor;
  std::shared_ptr<const predictor_internal::ContextData> data_;
};

struct StepInput {
  const EncodedObservation* context = nullptr;
  const float* action = nullptr;  // horizon x action_dim, normalized
  int timestep = 0;               // in [0, num_train_timesteps)
};

struct StepOutput {
  std::vector<float> eps;    // horizon x action_dim
  std::vector<float> width;  // horizon, in width_scale_m units (the caller scales)
};

class NoisePredictor {
 public:
  // Loads <model_dir>/config.json and <model_dir>/model.safetensors and checks them: every
  // expected tensor present, none extra, F32, the shapes the config implies, finite values.
  static StatusOr<std::shared_ptr<const NoisePredictor>> Load(const std::string& model_dir);
  static StatusOr<std::shared_ptr<const NoisePredictor>> Create(PredictorConfig config,
                                                                const SafetensorsFile& weights);
  ~NoisePredictor();

  const PredictorConfig& config() const { return config_; }
  std::int64_t ParameterCount() const;

  // Batched encode. kInvalidArgument (naming the request index and field) for a cloud
  // with too few points, non-finite values, a wrong instruction length, or no (or a
  // non-finite) gripper pose for a model that reads it. `threads` > 1 splits the
  // point MLP's groups over the process's kept helper threads (those idle): the same
  // numbers, each group's rows being computed alone (dense.h).
  StatusOr<std::vector<EncodedObservation>> Encode(const std::vector<Observation>& batch, int threads = 1) const;

  // Batched step; `outputs` is resized to the batch. Thread-safe (const, no shared state).
  Status Step(const std::vector<StepInput>& batch, std::vector<StepOutput>* outputs) const;

  // Multiply-adds of one Step per request and of one Encode per request (for GFLOP/s).
  double StepMacsPerRequest() const;
  double EncodeMacsPerRequest() const;

 private:
  NoisePredictor(PredictorConfig config, std::unique_ptr<predictor_internal::Weights> weights);
  // `first_index`: the chunk's position in the caller's batch, for error messages.
  StatusOr<std::vector<EncodedObservation>> EncodeChunk(const std::vector<Observation>& batch,
                                                        std::size_t first_index, int threads) const;
  PredictorConfig config_;
  std::unique_ptr<predictor_internal::Weights> weights_;
};

}  // namespace adpro
