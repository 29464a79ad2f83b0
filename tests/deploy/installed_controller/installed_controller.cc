// The smallest robot controller on the installed libadpro_client: waits for a server, sends
// one denoise request on a synthetic scene and says whether the reply is OK.
//   installed_controller DOMAIN SERVICE [PROFILES_FILE [WAIT_S]]
// (positional: the example needs no option library beyond the client's own dependencies)
// Exit status 0 and "installed_controller: OK" on stdout only for an OK reply with actions.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "adpro/client/client.h"

namespace {

// Points on the surface of an axis-aligned cube, appended as flat x y z triples.
void AddCubeSurface(float cx, float cy, float cz, float half, int count, std::mt19937* rng, std::vector<float>* xyz) {
  std::uniform_real_distribution<float> u(-half, half);
  std::uniform_int_distribution<int> face(0, 5);
  for (int i = 0; i < count; ++i) {
    float p[3] = {u(*rng), u(*rng), u(*rng)};
    const int f = face(*rng);
    p[f / 2] = (f % 2 == 0) ? -half : half;
    xyz->insert(xyz->end(), {cx + p[0], cy + p[1], cz + p[2]});
  }
}

// The default model's instruction_dim (models/adp-reference/1/config.json).
constexpr int kInstructionDim = 512;

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 5) {
    std::fprintf(stderr, "usage: installed_controller DOMAIN SERVICE [PROFILES_FILE [WAIT_S]]\n");
    return 2;
  }
  adpro::client::ClientOptions options;
  options.domain_id = std::atoi(argv[1]);
  options.service = argv[2];
  if (argc > 3) options.profiles_file = argv[3];
  const int wait_s = argc > 4 ? std::atoi(argv[4]) : 120;
  options.model_control = false;  // a controller only asks for actions

  std::string error;
  auto client = adpro::client::Client::Create(options, &error);
  if (!client) return std::fprintf(stderr, "installed_controller: %s\n", error.c_str()), 1;
  if (!client->WaitForServer(std::chrono::seconds(wait_s))) {
    return std::fprintf(stderr, "installed_controller: no server ready on domain %d, service '%s' within %d s\n",
                        options.domain_id, options.service.c_str(), wait_s), 1;
  }

  // A 4 cm cube held 2-6 cm below the palm of a gripper at (0.5, 0, 0.12), axis-aligned;
  // the scene: a table at z = 0 with two such cubes on it (the twins of place-twin).
  const double gripper_position[3] = {0.5, 0.0, 0.12};
  std::mt19937 rng(7);
  std::vector<float> gripper;
  AddCubeSurface(0.5f, 0.0f, 0.08f, 0.02f, 256, &rng, &gripper);
  std::vector<float> scene;
  std::uniform_real_distribution<float> table_x(0.3f, 0.7f), table_y(-0.25f, 0.25f);
  for (int i = 0; i < 1536; ++i) scene.insert(scene.end(), {table_x(rng), table_y(rng), 0.0f});
  AddCubeSurface(0.4f, -0.12f, 0.02f, 0.02f, 256, &rng, &scene);
  AddCubeSurface(0.6f, 0.12f, 0.02f, 0.02f, 256, &rng, &scene);

  adpro::msg::DenoiseRequest request = adpro::client::DefaultRequest();
  request.gripper_cloud(gripper);
  request.scene_cloud(scene);
  request.instruction_embedding(std::vector<float>(kInstructionDim, 1.0f / std::sqrt(float{kInstructionDim})));
  request.instruction_tokens(1);
  request.gripper_pose().position({gripper_position[0], gripper_position[1], gripper_position[2]});
  request.gripper_pose().orientation_xyzw({0.0, 0.0, 0.0, 1.0});
  request.gripper_width(0.08f);
  request.options().seed(1);

  const adpro::client::CallResult result = client->Denoise(request, std::chrono::seconds(60));
  if (result.code != adpro::client::CallCode::kOk) {
    return std::fprintf(stderr, "installed_controller: call failed: %s %s\n", adpro::client::CallCodeName(result.code),
                        result.message.c_str()), 1;
  }
  const adpro::msg::DenoiseReply& reply = result.reply;
  if (reply.status() != adpro::msg::STATUS_OK || reply.actions().empty()) {
    return std::fprintf(stderr, "installed_controller: reply status %d, %zu actions: %s\n",
                        static_cast<int>(reply.status()), reply.actions().size(), reply.message().c_str()), 1;
  }
  const auto& p = reply.actions().back().pose().position();
  std::printf("installed_controller: OK: %zu actions from %s v%llu in %.1f ms, last at (%.3f, %.3f, %.3f)\n",
              reply.actions().size(), reply.model_name().c_str(), static_cast<unsigned long long>(reply.model_version()),
              result.latency_ms, p[0], p[1], p[2]);
  return 0;
}
