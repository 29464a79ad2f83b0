// adpro-task: writes place-twin episodes for the trainer (safetensors shards) and dumps
// single episodes as PCD files for a look.
//
//   adpro-task --split train --count 20000 --out data/train
//   adpro-task --split test --dump 3 --out /tmp/episode   # scene.pcd, gripper.pcd, ...
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/cloud/pcd_io.h"
#include "adpro/cloud/subsample.h"
#include "adpro/geometry/rotation.h"
#include "adpro/logging.h"
#include "adpro/task/place_twin.h"
#include "adpro/task/shapes.h"
#include "adpro/tensor/safetensors.h"

namespace {

using adpro::task::Episode;

struct Shard {
  std::vector<float> scene, gripper, instruction;
  std::vector<float> current_position, current_rotation6d, current_width;
  std::vector<float> target_position, target_rotation6d, target_width;
  std::vector<std::int64_t> copies, seed, held_shape;
  std::int64_t count = 0;
};

void AppendPose(const adpro::Pose& pose, std::vector<float>* position, std::vector<float>* rotation6d) {
  for (int k = 0; k < 3; ++k) position->push_back(static_cast<float>(pose.position[k]));
  const adpro::Rotation6d r = adpro::Rotation6dFromRotation(pose.Rotation());
  for (int k = 0; k < 6; ++k) rotation6d->push_back(static_cast<float>(r[k]));
}

void AppendCloud(const adpro::PointCloud& cloud, std::vector<float>* out) {
  for (const auto& p : cloud.points) out->insert(out->end(), {p.x(), p.y(), p.z()});
}

nlohmann::json PoseJson(const adpro::Pose& pose) {
  const auto q = adpro::QuaternionToXyzw(pose.orientation);
  return {{"position", {pose.position.x(), pose.position.y(), pose.position.z()}},
          {"orientation_xyzw", q}};
}

nlohmann::json EpisodeJson(const Episode& e) {
  const auto& library = adpro::task::ShapeLibrary();
  nlohmann::json objects = nlohmann::json::array();
  for (const auto& o : e.objects) {
    objects.push_back({{"shape", library[static_cast<std::size_t>(o.shape_index)].name},
                       {"pose", PoseJson(o.world_T_object)}});
  }
  return {{"seed", e.seed},
          {"copies", e.copies},
          {"held_shape", library[static_cast<std::size_t>(e.held_shape)].name},
          {"instruction", e.instruction_text},
          {"objects", objects},
          {"target_object", e.target_object},
          {"scene_points", e.scene.size()},
          {"gripper_points", e.gripper.size()},
          {"gripper_current", PoseJson(e.world_T_gripper_current)},
          {"gripper_width_current_m", e.gripper_width_current_m},
          {"gripper_target", PoseJson(e.world_T_gripper_target)},
          {"gripper_width_target_m", e.gripper_width_target_m}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Generate place-twin episodes (safetensors shards for training, or PCD dumps)"};
  std::string split_name = "train";
  std::string copies_mode = "1";
  std::string out_dir;
  std::uint64_t first = 0;
  std::uint64_t count = 1000;
  std::int64_t shard_size = 4096;
  std::size_t scene_points = 1024;
  std::size_t gripper_points = 256;
  std::int64_t dump_index = -1;
  std::string log_level = "info";
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--copies", copies_mode, "1, 2, or mixed (alternating)")->capture_default_str();
  app.add_option("--first", first, "index of the first episode within the split")->capture_default_str();
  app.add_option("--count", count, "episodes to write")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--shard-size", shard_size, "episodes per shard file")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--scene-points", scene_points, "scene points per episode (seeded random subsample)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--gripper-points", gripper_points, "gripper points per episode")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--dump", dump_index, "write this one episode as scene.pcd, gripper.pcd, "
                 "target_gripper.pcd and episode.json instead of shards");
  app.add_option("--out", out_dir, "output folder")->required();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (auto s = adpro::SetLogLevel(log_level); !s.ok()) {
    std::fprintf(stderr, "adpro-task: %s\n", s.ToString().c_str());
    return 2;
  }
  auto split = adpro::task::ParseSplit(split_name);
  if (!split.ok()) {
    std::fprintf(stderr, "adpro-task: --split: %s\n", split.status().message().c_str());
    return 2;
  }
  if (copies_mode != "1" && copies_mode != "2" && copies_mode != "mixed") {
    std::fprintf(stderr, "adpro-task: --copies must be 1, 2 or mixed, got '%s'\n", copies_mode.c_str());
    return 2;
  }
  const adpro::task::SeedRange range = adpro::task::SplitSeeds(*split);
  const std::uint64_t last = dump_index >= 0 ? static_cast<std::uint64_t>(dump_index) : first + count - 1;
  if (range.begin + last >= range.end) {
    std::fprintf(stderr, "adpro-task: episode index %llu is beyond the %s split (%llu episodes)\n",
                 static_cast<unsigned long long>(last), split_name.c_str(),
                 static_cast<unsigned long long>(range.end - range.begin));
    return 2;
  }
  std::filesystem::create_directories(out_dir);
  const auto copies_for = [&](std::uint64_t index) {
    if (copies_mode == "mixed") return static_cast<int>(1 + index % 2);
    return std::stoi(copies_mode);
  };
  const auto generate = [&](std::uint64_t index) {
    adpro::task::PlaceTwinOptions options;
    options.copies = copies_for(index);
    return adpro::task::GeneratePlaceTwin(options, range.begin + index);
  };

  if (dump_index >= 0) {
    auto episode = generate(static_cast<std::uint64_t>(dump_index));
    if (!episode.ok()) {
      std::fprintf(stderr, "adpro-task: %s\n", episode.status().ToString().c_str());
      return 1;
    }
    const std::filesystem::path dir(out_dir);
    const adpro::Pose move = episode->world_T_gripper_target * episode->world_T_gripper_current.Inverse();
    adpro::PointCloud placed;
    for (const auto& p : episode->gripper.points) placed.points.push_back(move.Apply(p.cast<double>()).cast<float>());
    for (const auto& [name, cloud] : {std::pair<const char*, const adpro::PointCloud*>{"scene.pcd", &episode->scene},
                                      {"gripper.pcd", &episode->gripper},
                                      {"target_gripper.pcd", &placed}}) {
      if (auto s = adpro::WritePcd((dir / name).string(), *cloud); !s.ok()) {
        std::fprintf(stderr, "adpro-task: %s\n", s.ToString().c_str());
        return 1;
      }
    }
    std::ofstream((dir / "episode.json").string()) << EpisodeJson(*episode).dump(2) << "\n";
    // The instruction vector as `adpro denoise --embedding` reads it: a JSON array of floats.
    std::ofstream((dir / "instruction_embedding.json").string()) << nlohmann::json(episode->instruction).dump() << "\n";
    std::printf("%s\n", EpisodeJson(*episode).dump(2).c_str());
    return 0;
  }

  const adpro::WorkspaceBounds bounds = adpro::task::PlaceTwinWorkspace();
  const nlohmann::json workspace = {{"min", {bounds.min_m.x(), bounds.min_m.y(), bounds.min_m.z()}},
                                    {"max", {bounds.max_m.x(), bounds.max_m.y(), bounds.max_m.z()}}};
  Shard shard;
  int shard_index = 0;
  const auto flush = [&]() -> bool {
    if (shard.count == 0) return true;
    const std::int64_t e = shard.count;
    const auto ns = static_cast<std::int64_t>(scene_points);
    const auto ng = static_cast<std::int64_t>(gripper_points);
    std::vector<adpro::TensorToWrite> tensors = {
        adpro::FloatTensor("scene", {e, ns, 3}, shard.scene),
        adpro::FloatTensor("gripper", {e, ng, 3}, shard.gripper),
        adpro::FloatTensor("instruction", {e, adpro::task::kInstructionDim}, shard.instruction),
        adpro::FloatTensor("current_position", {e, 3}, shard.current_position),
        adpro::FloatTensor("current_rotation6d", {e, 6}, shard.current_rotation6d),
        adpro::FloatTensor("current_width", {e}, shard.current_width),
        adpro::FloatTensor("target_position", {e, 3}, shard.target_position),
        adpro::FloatTensor("target_rotation6d", {e, 6}, shard.target_rotation6d),
        adpro::FloatTensor("target_width", {e}, shard.target_width),
        adpro::Int64Tensor("copies", {e}, shard.copies),
        adpro::Int64Tensor("seed", {e}, shard.seed),
        adpro::Int64Tensor("held_shape", {e}, shard.held_shape)};
    char name[64];
    std::snprintf(name, sizeof(name), "shard-%05d.safetensors", shard_index++);
    const auto path = (std::filesystem::path(out_dir) / name).string();
    const auto status = adpro::WriteSafetensors(
        path, tensors, {{"task", "place-twin"}, {"split", split_name}, {"workspace", workspace.dump()}});
    if (!status.ok()) {
      std::fprintf(stderr, "adpro-task: %s\n", status.ToString().c_str());
      return false;
    }
    std::fprintf(stderr, "adpro-task: wrote %s (%lld episodes)\n", path.c_str(), static_cast<long long>(e));
    shard = Shard{};
    return true;
  };

  for (std::uint64_t index = first; index < first + count; ++index) {
    auto episode = generate(index);
    if (!episode.ok()) {
      std::fprintf(stderr, "adpro-task: episode %llu: %s\n", static_cast<unsigned long long>(index),
                   episode.status().ToString().c_str());
      return 1;
    }
    if (episode->scene.size() < scene_points || episode->gripper.size() < gripper_points) {
      std::fprintf(stderr, "adpro-task: episode %llu has %zu scene / %zu gripper points, fewer than asked\n",
                   static_cast<unsigned long long>(index), episode->scene.size(), episode->gripper.size());
      return 1;
    }
    // The same subsampling the server applies to a request (seeded by the episode).
    AppendCloud(adpro::RandomSubsample(episode->scene, scene_points, episode->seed * 2 + 1), &shard.scene);
    AppendCloud(adpro::RandomSubsample(episode->gripper, gripper_points, episode->seed * 2 + 2), &shard.gripper);
    shard.instruction.insert(shard.instruction.end(), episode->instruction.begin(), episode->instruction.end());
    AppendPose(episode->world_T_gripper_current, &shard.current_position, &shard.current_rotation6d);
    shard.current_width.push_back(static_cast<float>(episode->gripper_width_current_m));
    AppendPose(episode->world_T_gripper_target, &shard.target_position, &shard.target_rotation6d);
    shard.target_width.push_back(static_cast<float>(episode->gripper_width_target_m));
    shard.copies.push_back(episode->copies);
    shard.seed.push_back(static_cast<std::int64_t>(episode->seed));
    shard.held_shape.push_back(episode->held_shape);
    if (++shard.count == shard_size && !flush()) return 1;
  }
  return flush() ? 0 : 1;
}
