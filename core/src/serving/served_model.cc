#include "adpro/serving/served_model.h"

#include <cmath>
#include <random>

#include "adpro/pipeline/policy.h"

namespace adpro {
namespace {

PointCloud RandomBox(std::size_t count, float half_extent, float z_offset, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-half_extent, half_extent);
  PointCloud cloud;
  cloud.points.reserve(count);
  for (std::size_t i = 0; i < count; ++i) cloud.points.emplace_back(0.5f + u(rng), u(rng), z_offset + u(rng));
  return cloud;
}

}  // namespace

Status RunCanaryInference(const NoisePredictor& predictor) {
  const PredictorConfig& config = predictor.config();
  std::mt19937 rng(7);
  const PointCloud scene = RandomBox(static_cast<std::size_t>(config.scene_points), 0.2f, 0.0f, rng);
  const PointCloud gripper = RandomBox(static_cast<std::size_t>(config.gripper_points), 0.05f, 0.2f, rng);
  std::vector<float> instruction(static_cast<std::size_t>(config.instruction_dim),
                                 1.0f / std::sqrt(static_cast<float>(config.instruction_dim)));
  // The gripper above the scene's box, unturned (read only by a model with proprioception).
  Pose gripper_pose;
  gripper_pose.position = Vector3(0.5, 0.0, 0.2);
  auto contexts = predictor.Encode({{&scene, &gripper, &instruction, &gripper_pose}});
  if (!contexts.ok()) return Internal("canary inference: encode failed: " + contexts.status().message());
  for (const float v : (*contexts)[0].Tokens()) {
    if (!std::isfinite(v)) return Internal("canary inference: encode gave a non-finite context token");
  }
  std::vector<float> action(static_cast<std::size_t>(config.horizon * config.action_dim), 0.1f);
  std::vector<StepOutput> outputs;
  const int t = config.schedule.num_train_timesteps / 2;
  if (Status s = predictor.Step({{&(*contexts)[0], action.data(), t}}, &outputs); !s.ok()) {
    return Internal("canary inference: step failed: " + s.message());
  }
  for (const float v : outputs[0].eps) {
    if (!std::isfinite(v)) return Internal("canary inference: step gave a non-finite eps");
  }
  for (const float v : outputs[0].width) {
    if (!std::isfinite(v)) return Internal("canary inference: step gave a non-finite width");
  }
  return Status::Ok();
}

StatusOr<std::shared_ptr<const ServedModel>> LoadServedModel(const std::string& name, std::uint64_t version,
                                                             const std::string& directory) {
  auto predictor = NoisePredictor::Load(directory);
  if (!predictor.ok()) return predictor.status();
  auto schedule = ScheduleForModel((*predictor)->config());
  if (!schedule.ok()) return schedule.status();
  if (Status s = RunCanaryInference(**predictor); !s.ok()) return s;
  auto model = std::make_shared<ServedModel>(ServedModel{name, version, directory, *predictor, *schedule});
  return std::shared_ptr<const ServedModel>(std::move(model));
}

}  // namespace adpro
