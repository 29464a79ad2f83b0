// adpro-sim-controller: a simulated robot controller. It runs place-twin episodes against
// adpro-server over DDS: sends each episode's gripper and scene clouds, instruction and
// current pose, executes the returned action in the synthetic scene (lays the held object
// where the action puts it) and prints success and latency.
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>

#include "adpro/client/client.h"
#include "adpro/percentile.h"
#include "episode_request.h"
#include "reply_json.h"

using namespace adpro;
using namespace adpro::client;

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
  CLI11_PARSE(app, argc, argv);

  auto split = task::ParseSplit(split_name);
  if (!split.ok()) return std::fprintf(stderr, "--split: %s\n", split.status().message().c_str()), 2;
  if (!security_folder.empty()) options.security = wire::SecurityFilesInFolder(security_folder);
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
    auto made = MakeEpisodes(*split, copies, 1, first + static_cast<std::uint64_t>(i));
    if (!made.ok()) return std::fprintf(stderr, "%s\n", made.status().message().c_str()), 1;
    const task::Episode& episode = (*made)[0];
    msg::DenoiseRequest request = RequestFromEpisode(episode);
    settings.seed = episode.seed + 1;
    if (auto s = ApplySettings(settings, &request); !s.ok()) return std::fprintf(stderr, "%s\n", s.message().c_str()), 2;
    const CallResult r =
        client->Denoise(std::move(request), CallOptions{std::chrono::milliseconds(timeout_ms), retry_on_server_lost});
    if (r.code != CallCode::kOk) {
      std::printf("episode %2d  seed %llu: %s (%s)\n", i, static_cast<unsigned long long>(episode.seed),
                  CallCodeName(r.code), r.message.c_str());
      continue;
    }
    if (r.reply.status() != msg::STATUS_OK || r.reply.actions().empty()) {
      std::printf("episode %2d  seed %llu: %s: %s\n", i, static_cast<unsigned long long>(episode.seed),
                  WireStatusName(r.reply.status()), r.reply.message().c_str());
      continue;
    }
    ++answered;
    // Execute: move the gripper to the action's pose and let go of the object there.
    const msg::Pose& p = r.reply.actions()[0].pose();
    auto pose = PoseFromWire(p.position(), p.orientation_xyzw(), "action");
    if (!pose.ok()) return std::fprintf(stderr, "%s\n", pose.status().message().c_str()), 1;
    const task::PlacementResult placed = task::EvaluatePlacement(episode, *pose);
    successes += placed.success ? 1 : 0;
    latency.push_back(r.latency_ms);
    server_total.push_back(r.reply.timing_ms().total());
    position_error.push_back(placed.position_error_m);
    std::printf("episode %2d  seed %llu  %-9s  position error %5.1f cm  rotation error %5.1f deg  latency %6.1f ms  "
                "(server %.1f ms, INC %s)  \"%s\"\n",
                i, static_cast<unsigned long long>(episode.seed), placed.success ? "SUCCESS" : "miss",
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
