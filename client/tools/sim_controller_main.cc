// adpro-sim-controller: a simulated robot controller. It runs place-twin episodes against
// adpro-server over DDS: sends each episode's gripper and scene clouds, instruction and
// current pose, executes the returned action in the synthetic scene (lays the held object
// where the action puts it) and prints success and latency. With --save-dir it also writes,
// per episode, a picture of the answer (episode_<k>.ply, scene_picture.h) and what the
// controller found (episode_<k>.json), k the episode's index within its split.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/client/client.h"
#include "adpro/percentile.h"
#include "adpro/task/shapes.h"
#include "episode_request.h"
#include "reply_json.h"
#include "scene_picture.h"

using namespace adpro;
using namespace adpro::client;

namespace {

// The sidecar of episode_<k>.ply: the episode, the outcome, and the poses a renderer marks
// (bench/render_episode.py). The parts are listed in the file's order.
nlohmann::json EpisodeJson(const task::Episode& e, std::uint64_t index, const std::string& split,
                           const task::PlacementResult& placed, const Pose& action, const CallResult& r,
                           const std::vector<ColoredCloud>& picture) {
  nlohmann::json parts = nlohmann::json::array();
  for (std::size_t i = 0; i < picture.size(); ++i) {
    const Rgb& c = picture[i].color;
    parts.push_back({{"name", kScenePictureParts[i]},
                     {"color", {c.red, c.green, c.blue}},
                     {"points", picture[i].cloud.size()}});
  }
  nlohmann::json objects = nlohmann::json::array();
  for (const task::PlacedObject& o : e.objects) {
    objects.push_back({{"shape", task::ShapeLibrary()[static_cast<std::size_t>(o.shape_index)].name},
                       {"pose", PoseJson(o.world_T_object)}});
  }
  return {{"split", split},
          {"episode", index},
          {"seed", e.seed},
          {"copies", e.copies},
          {"instruction", e.instruction_text},
          {"success", placed.success},
          {"position_error_m", placed.position_error_m},
          {"rotation_error_deg", placed.rotation_error_rad * 180 / M_PI},
          {"latency_ms", r.latency_ms},
          {"server_total_ms", r.reply.timing_ms().total()},
          {"inc_used", r.reply.registration().used()},
          {"registration_fitness", r.reply.registration().fitness()},
          {"inc_note", r.reply.registration().message()},  // why INC was not used, if not
          {"actions", r.reply.actions().size()},
          {"gripper_current", PoseJson(e.world_T_gripper_current)},
          {"gripper_action", PoseJson(action)},
          {"gripper_target", PoseJson(e.world_T_gripper_target)},  // ground truth
          {"held_shape", task::ShapeLibrary()[static_cast<std::size_t>(e.held_shape)].name},
          {"objects", objects},  // on the table
          {"target_object", e.target_object},  // into objects: the instructed twin
          {"instructed_twin", PoseJson(e.objects[static_cast<std::size_t>(e.target_object)].world_T_object)},
          {"parts", parts}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"adpro-sim-controller: place-twin episodes against adpro-server, with success and latency"};
  ClientOptions options;
  int episodes = 10, copies = 1, timeout_ms = 30'000, wait_ms = 60'000;
  std::uint64_t first = 0;
  std::string split_name = "test";
  RequestSettings settings;
  app.add_option("--domain", options.domain_id, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  app.add_option("--service", options.service, "service name")->capture_default_str();
  app.add_option("--profiles", options.profiles_file, "Fast DDS XML profiles file");
  app.add_option("--profile", options.participant_profile, "participant profile in that file");
  std::string security_folder;
  app.add_option("--security", security_folder,
                 "DDS Security: this robot's folder made by deploy/security/adpro-pki enroll");
  app.add_option("--episodes", episodes, "episodes to run")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--first", first, "first episode index within the split")->capture_default_str();
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--copies", copies, "twins per episode: 1 or 2")->capture_default_str()->check(CLI::Range(1, 2));
  app.add_option("--steps", settings.steps, "denoising steps (0 = the server's default)")->capture_default_str();
  app.add_option("--timeout-ms", timeout_ms, "per request")->capture_default_str();
  app.add_option("--wait-ms", wait_ms, "how long to wait for the server to be ready")->capture_default_str();
  bool retry_on_server_lost = false;
  app.add_flag("--retry-on-server-lost", retry_on_server_lost,
               "a request whose server instance is lost is sent once more to another");
  app.add_option("--instance", options.instance, "send to this server instance only (its server_id)");
  std::string save_dir;
  app.add_option("--save-dir", save_dir,
                 "write episode_<k>.ply (scene, gripper now and at the action) and episode_<k>.json here");
  CLI11_PARSE(app, argc, argv);

  auto split = task::ParseSplit(split_name);
  if (!split.ok()) return std::fprintf(stderr, "--split: %s\n", split.status().message().c_str()), 2;
  if (!security_folder.empty()) options.security = wire::SecurityFilesInFolder(security_folder);
  if (std::error_code ec; !save_dir.empty() && !std::filesystem::create_directories(save_dir, ec) && ec) {
    return std::fprintf(stderr, "--save-dir: cannot create %s: %s\n", save_dir.c_str(), ec.message().c_str()), 2;
  }
  options.model_control = false;  // a robot's controller: actions and status only
  std::string error;
  auto client = Client::Create(options, &error);
  if (!client) return std::fprintf(stderr, "adpro-sim-controller: %s\n", error.c_str()), 1;
  if (const std::string& refused = client->Refused(Operation::kDenoise); !refused.empty()) {
    return std::fprintf(stderr, "adpro-sim-controller: not permitted: %s\n", refused.c_str()), 1;
  }
  std::printf("waiting for adpro-server (service '%s', domain %d)...\n", options.service.c_str(), options.domain_id);
  if (!client->WaitForServer(std::chrono::milliseconds(wait_ms))) {
    return std::fprintf(stderr, "adpro-sim-controller: no server matched within %d ms\n", wait_ms), 1;
  }
  int successes = 0, answered = 0;
  std::vector<double> latency, server_total, position_error;
  for (int i = 0; i < episodes; ++i) {
    // The episode's index within its split: what --first takes and episode_<k> is named after.
    const std::uint64_t index = first + static_cast<std::uint64_t>(i);
    auto made = MakeEpisodes(*split, copies, 1, index);
    if (!made.ok()) return std::fprintf(stderr, "%s\n", made.status().message().c_str()), 1;
    const task::Episode& episode = (*made)[0];
    msg::DenoiseRequest request = RequestFromEpisode(episode);
    settings.seed = episode.seed + 1;
    if (auto s = ApplySettings(settings, &request); !s.ok()) return std::fprintf(stderr, "%s\n", s.message().c_str()), 2;
    const CallResult r =
        client->Denoise(std::move(request), CallOptions{std::chrono::milliseconds(timeout_ms), retry_on_server_lost});
    if (r.code != CallCode::kOk) {
      std::printf("episode %2llu  seed %llu: %s (%s)\n", static_cast<unsigned long long>(index),
                  static_cast<unsigned long long>(episode.seed), CallCodeName(r.code), r.message.c_str());
      continue;
    }
    if (r.reply.status() != msg::STATUS_OK || r.reply.actions().empty()) {
      std::printf("episode %2llu  seed %llu: %s: %s\n", static_cast<unsigned long long>(index),
                  static_cast<unsigned long long>(episode.seed), WireStatusName(r.reply.status()),
                  r.reply.message().c_str());
      continue;
    }
    ++answered;
    // Execute: move the gripper along the trajectory and let go of the object at its end.
    auto pose = TargetActionPose(r.reply);
    if (!pose.ok()) return std::fprintf(stderr, "%s\n", pose.status().message().c_str()), 1;
    const task::PlacementResult placed = task::EvaluatePlacement(episode, *pose);
    if (!save_dir.empty()) {
      const std::filesystem::path stem = std::filesystem::path(save_dir) / ("episode_" + std::to_string(index));
      const std::vector<ColoredCloud> picture =
          ComposeScenePicture({episode.scene, episode.gripper, episode.world_T_gripper_current, *pose});
      const Status saved = WriteColoredPly(stem.string() + ".ply", picture);
      if (!saved.ok()) return std::fprintf(stderr, "--save-dir: %s\n", saved.message().c_str()), 1;
      std::ofstream sidecar(stem.string() + ".json");
      sidecar << EpisodeJson(episode, index, split_name, placed, *pose, r, picture).dump(2) << "\n";
      if (!sidecar) return std::fprintf(stderr, "--save-dir: cannot write %s.json\n", stem.c_str()), 1;
    }
    successes += placed.success ? 1 : 0;
    latency.push_back(r.latency_ms);
    server_total.push_back(r.reply.timing_ms().total());
    position_error.push_back(placed.position_error_m);
    std::printf("episode %2llu  seed %llu  %-9s  position error %5.1f cm  rotation error %5.1f deg  latency %6.1f ms  "
                "(server %.1f ms, INC %s)  \"%s\"\n",
                static_cast<unsigned long long>(index), static_cast<unsigned long long>(episode.seed),
                placed.success ? "SUCCESS" : "miss",
                placed.position_error_m * 100, placed.rotation_error_rad * 180 / M_PI, r.latency_ms,
                r.reply.timing_ms().total(), r.reply.registration().used() ? "used" : "not used",
                episode.instruction_text.c_str());
  }
  std::printf("\nsuccess %d / %d episodes (%.0f%%), %d answered; latency p50 %.1f ms, p95 %.1f ms; server time p50 %.1f "
              "ms; median position error %.1f cm\n",
              successes, episodes, 100.0 * successes / episodes, answered, Percentile(latency, 0.5), Percentile(latency, 0.95),
              Percentile(server_total, 0.5), Percentile(position_error, 0.5) * 100);
  return answered == episodes ? 0 : 1;
}
