// adpro: the command-line client of adpro-server.
//   adpro status                         the latest ServerStatus, as JSON
//   adpro instances                      every server instance of the fleet, as JSON
//   adpro denoise --gripper G.pcd --scene S.pcd --embedding E.json --pose x y z qx qy qz qw
//                 [--save-scene out.ply]   (scene, gripper now and at the action: docs/pictures.md)
//   adpro load --concurrency 1,8,32 --rate 20 --duration 10 --json out.json   (benchmark B4)
//   adpro models list | load NAME VERSION | rollback NAME                      (hot swap)
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/client/client.h"
#include "adpro/cloud/pcd_io.h"
#include "episode_request.h"
#include "load_benchmark.h"
#include "reply_json.h"
#include "scene_picture.h"

namespace {

using namespace adpro;
using namespace adpro::client;

struct Connection {
  ClientOptions options;
  std::string security_folder;
  int timeout_ms = 10'000;
  int wait_ms = 10'000;  // for a server to match
  int min_instances = 1;  // wait for this many ready instances before the first call
};

void AddConnectionOptions(CLI::App* app, Connection* c) {
  app->add_option("--domain", c->options.domain_id, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  app->add_option("--service", c->options.service, "service name (topics rq/<service>/denoiseRequest, ...)")
      ->capture_default_str();
  app->add_option("--profiles", c->options.profiles_file, "Fast DDS XML profiles file");
  app->add_option("--profile", c->options.participant_profile, "participant profile in that file");
  app->add_option("--security", c->security_folder,
                  "DDS Security: this participant's folder made by deploy/security/adpro-pki enroll");
  app->add_option("--timeout-ms", c->timeout_ms, "per call")->capture_default_str()->check(CLI::PositiveNumber);
  app->add_option("--wait-ms", c->wait_ms, "how long to wait for a server to match")->capture_default_str();
  app->add_option("--instance", c->options.instance, "send to this server instance only (its server_id)");
}

// Waits until `c.min_instances` instances are ready and matched (a fleet's load spreads from
// the first call); false, said on stderr, when they are not within --wait-ms.
bool WaitForInstances(const Connection& c, Client& client) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(c.wait_ms);
  if (!client.WaitForServer(std::chrono::milliseconds(c.wait_ms))) {
    std::fprintf(stderr, "adpro: no server matched within %d ms\n", c.wait_ms);
    return false;
  }
  for (;;) {
    int ready = 0;
    for (const auto& i : client.Instances()) ready += i.alive && i.ready && i.matched;
    if (ready >= c.min_instances) return true;
    if (std::chrono::steady_clock::now() >= until) {
      std::fprintf(stderr, "adpro: %d of --min-instances %d ready and matched within %d ms\n", ready, c.min_instances,
                   c.wait_ms);
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void AddRequestOptions(CLI::App* app, RequestSettings* s) {
  app->add_option("--steps", s->steps, "denoising steps (0 = the server's default)")->capture_default_str();
  app->add_option("--sampler", s->sampler, "ddpm or ddim")->capture_default_str();
  app->add_option("--guidance", s->guidance, "default, paper or dsg")->capture_default_str();
  app->add_flag("!--no-inc", s->use_inc, "no task-aware initialization (registration)");
  app->add_flag("!--no-og", s->use_og, "no observation guidance");
  app->add_flag("!--no-sgc", s->use_sgc, "no spherical Gaussian constraint");
  app->add_option("--seed", s->seed, "0 = the server draws one")->capture_default_str();
  app->add_option("--deadline-ms", s->deadline_ms, "0 = the server's default")->capture_default_str();
  app->add_option("--model", s->model_name, "model name (empty = the server's default)");
  app->add_option("--model-version", s->model_version, "pin a version (0 = the serving one)")->capture_default_str();
}

// A client, or nullptr with the reason printed; also when its permissions refuse `op`.
std::unique_ptr<Client> Connect(const Connection& c, Operation op) {
  std::string error;
  ClientOptions options = c.options;
  options.denoise = op == Operation::kDenoise;
  options.status = op != Operation::kModelControl;  // denoise and load read it at the end
  options.model_control = op == Operation::kModelControl;
  if (!c.security_folder.empty()) options.security = wire::SecurityFilesInFolder(c.security_folder);
  auto client = Client::Create(options, &error);
  if (!client) {
    std::fprintf(stderr, "adpro: %s\n", error.c_str());
    return nullptr;
  }
  if (const std::string& refused = client->Refused(op); !refused.empty()) {
    std::fprintf(stderr, "adpro: not permitted: %s\n", refused.c_str());
    return nullptr;
  }
  return client;
}

// A status-only client that has received one status (or nullptr, said on stderr).
std::unique_ptr<Client> ConnectForStatus(const Connection& c, msg::ServerStatus* status) {
  auto client = Connect(c, Operation::kStatus);
  if (!client) return nullptr;
  if (!client->ReadStatus(status, std::chrono::milliseconds(c.wait_ms))) {
    std::fprintf(stderr, "adpro: no status from any server of service '%s' on domain %d within %d ms\n",
                 c.options.service.c_str(), c.options.domain_id, c.wait_ms);
    return nullptr;
  }
  return client;
}

int PrintStatus(const Connection& c) {
  msg::ServerStatus status;
  if (!ConnectForStatus(c, &status)) return 1;
  std::printf("%s\n", StatusJson(status).dump(2).c_str());
  return 0;
}

int PrintInstances(const Connection& c) {
  msg::ServerStatus status;
  auto client = ConnectForStatus(c, &status);
  if (!client) return 1;
  // The others' statuses arrive with the first (TRANSIENT_LOCAL), or within a status period.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::printf("%s\n", InstancesJson(client->Instances()).dump(2).c_str());
  return 0;
}

StatusOr<std::vector<float>> ReadEmbedding(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound("--embedding: cannot open " + path);
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    return j.get<std::vector<float>>();
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument("--embedding: " + path + " is not a JSON array of numbers: " + e.what());
  }
}

int Denoise(const Connection& c, const std::string& gripper_path, const std::string& scene_path,
            const std::string& embedding_path, const std::vector<double>& pose, float width,
            const RequestSettings& settings, const std::string& save_scene_path) {
  auto gripper = ReadPcd(gripper_path);
  if (!gripper.ok()) return std::fprintf(stderr, "adpro: --gripper: %s\n", gripper.status().message().c_str()), 2;
  auto scene = ReadPcd(scene_path);
  if (!scene.ok()) return std::fprintf(stderr, "adpro: --scene: %s\n", scene.status().message().c_str()), 2;
  auto embedding = ReadEmbedding(embedding_path);
  if (!embedding.ok()) return std::fprintf(stderr, "adpro: %s\n", embedding.status().message().c_str()), 2;
  msg::DenoiseRequest request = DefaultRequest();
  request.gripper_cloud(XyzFromCloud(gripper->cloud));
  request.scene_cloud(XyzFromCloud(scene->cloud));
  request.instruction_embedding(*embedding);
  request.instruction_tokens(1);
  request.gripper_pose().position({pose[0], pose[1], pose[2]});
  request.gripper_pose().orientation_xyzw({pose[3], pose[4], pose[5], pose[6]});
  request.gripper_width(width);
  if (auto s = ApplySettings(settings, &request); !s.ok()) return std::fprintf(stderr, "adpro: %s\n", s.message().c_str()), 2;
  // A picture that cannot be written is known before the request is sent.
  if (const std::filesystem::path folder = std::filesystem::path(save_scene_path).parent_path();
      !save_scene_path.empty() && !folder.empty() && !std::filesystem::is_directory(folder)) {
    return std::fprintf(stderr, "adpro: --save-scene: no folder %s\n", folder.c_str()), 2;
  }
  auto client = Connect(c, Operation::kDenoise);
  if (!client) return 1;
  if (!client->WaitForServer(std::chrono::milliseconds(c.wait_ms))) {
    std::fprintf(stderr, "adpro: no server of service '%s' matched on domain %d within %d ms\n", c.options.service.c_str(),
                 c.options.domain_id, c.wait_ms);
    return 1;
  }
  const CallResult r = client->Denoise(std::move(request), std::chrono::milliseconds(c.timeout_ms));
  if (r.code != CallCode::kOk) {
    std::fprintf(stderr, "adpro: %s: %s\n", CallCodeName(r.code), r.message.c_str());
    return 1;
  }
  nlohmann::json out = ReplyJson(r.reply);
  out["latency_ms"] = r.latency_ms;
  std::printf("%s\n", out.dump(2).c_str());
  if (r.reply.status() != msg::STATUS_OK) return 3;
  if (!save_scene_path.empty()) {
    std::fflush(stdout);  // the reply first, then any complaint about the picture
    auto current = PoseFromWire({pose[0], pose[1], pose[2]}, {pose[3], pose[4], pose[5], pose[6]}, "--pose");
    auto action = TargetActionPose(r.reply);
    Status saved = !current.ok() ? current.status() : !action.ok() ? action.status() : Status::Ok();
    if (saved.ok()) saved = SaveScenePicture(save_scene_path, {scene->cloud, gripper->cloud, *current, *action});
    if (!saved.ok()) return std::fprintf(stderr, "adpro: --save-scene: %s\n", saved.message().c_str()), 1;
  }
  return 0;
}

int Load(const Connection& c, LoadOptions options, const RequestSettings& settings, int episodes, int copies,
         const std::string& json_path, const std::string& csv_path, const std::string& calls_csv_path) {
  auto made = MakeEpisodes(task::Split::kTest, copies, static_cast<std::size_t>(episodes));
  if (!made.ok()) return std::fprintf(stderr, "adpro: %s\n", made.status().message().c_str()), 2;
  std::vector<msg::DenoiseRequest> payloads;
  for (const auto& e : *made) {
    payloads.push_back(RequestFromEpisode(e));
    if (auto s = ApplySettings(settings, &payloads.back()); !s.ok()) {
      return std::fprintf(stderr, "adpro: %s\n", s.message().c_str()), 2;
    }
  }
  auto client = Connect(c, Operation::kDenoise);
  if (!client) return 1;
  if (!WaitForInstances(c, *client)) return 1;
  options.timeout = std::chrono::milliseconds(c.timeout_ms);
  const auto results = RunLoad(*client, payloads, options);
  PrintLoadTable(results, std::cout);
  msg::ServerStatus status;
  nlohmann::json server_status = nullptr;
  if (client->ReadStatus(&status, std::chrono::milliseconds(2000))) server_status = StatusJson(status);
  const nlohmann::json instances = InstancesJson(client->Instances());
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << nlohmann::json{{"levels", LoadResultsJson(results)},
                          {"payload", {{"episodes", episodes}, {"copies", copies},
                                       {"request_bytes_approx", payloads[0].scene_cloud().size() * 4 +
                                                                    payloads[0].gripper_cloud().size() * 4}}},
                          {"server_status_after", server_status},
                          {"instances_after", instances},
                          {"client_replies", {{"received", client->replies_received()},
                                              {"for_other_clients", client->foreign_replies()}}}}
               .dump(2)
        << "\n";
  }
  if (!csv_path.empty()) {
    std::ofstream out(csv_path);
    WriteLoadCsv(results, out);
  }
  if (!calls_csv_path.empty()) {
    std::ofstream out(calls_csv_path);
    WriteCallsCsv(results, out);
  }
  bool accounted = true;
  for (const auto& r : results) {
    accounted = accounted && r.sent == r.replied + r.timed_out + r.not_sent + r.server_lost;
  }
  return accounted ? 0 : 4;
}

int Models(const Connection& c, msg::ModelCommand command, const std::string& name, std::uint64_t version) {
  auto client = Connect(c, Operation::kModelControl);
  if (!client) return 1;
  const ControlResult r = client->ModelControl(command, name, version, std::chrono::milliseconds(c.timeout_ms));
  if (r.code != CallCode::kOk) {
    std::fprintf(stderr, "adpro: %s: %s\n", CallCodeName(r.code), r.message.c_str());
    return 1;
  }
  std::printf("%s\n", ModelControlJson(r.reply).dump(2).c_str());
  return r.reply.status() == msg::STATUS_OK ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"adpro: client of adpro-server (denoise, status, load, models)"};
  app.require_subcommand(1);
  Connection connection;

  CLI::App* status = app.add_subcommand("status", "print the latest server status as JSON");
  AddConnectionOptions(status, &connection);

  CLI::App* instances = app.add_subcommand("instances", "print every server instance of the fleet as JSON");
  AddConnectionOptions(instances, &connection);

  CLI::App* denoise = app.add_subcommand("denoise", "send one request, print the reply as JSON");
  AddConnectionOptions(denoise, &connection);
  std::string gripper, scene, embedding;
  std::vector<double> pose;
  float width = 0.08f;
  RequestSettings settings;
  denoise->add_option("--gripper", gripper, "gripper cloud O0 (PCD, world frame, meters)")->required();
  denoise->add_option("--scene", scene, "scene cloud O1 (PCD, world frame, meters)")->required();
  denoise->add_option("--embedding", embedding, "instruction embedding: a JSON array of floats")->required();
  denoise->add_option("--pose", pose, "current gripper pose: x y z qx qy qz qw")->required()->expected(7);
  denoise->add_option("--width", width, "current gripper width, meters")->capture_default_str();
  std::string save_scene;
  denoise->add_option("--save-scene", save_scene,
                      "also write a PLY picture: scene grey, gripper now blue, at the (last) action green");
  AddRequestOptions(denoise, &settings);

  CLI::App* load = app.add_subcommand("load", "benchmark B4: closed and open loop load");
  AddConnectionOptions(load, &connection);
  LoadOptions load_options;
  int episodes = 16, copies = 1;
  std::string json_path, csv_path;
  load->add_option("--concurrency", load_options.concurrency, "closed-loop levels, e.g. 1,2,4,8,16,32,64")->delimiter(',');
  load->add_option("--rate", load_options.rates, "open-loop Poisson rates, requests/s, e.g. 10,20")->delimiter(',');
  load->add_option("--warmup", load_options.warmup_s, "seconds before each window")->capture_default_str();
  load->add_option("--duration", load_options.duration_s, "measuring window per level, seconds")->capture_default_str();
  load->add_option("--episodes", episodes, "distinct place-twin payloads (test split)")->capture_default_str();
  load->add_option("--copies", copies, "twins per episode: 1 or 2")->capture_default_str()->check(CLI::Range(1, 2));
  load->add_option("--json", json_path, "write the results as JSON");
  load->add_option("--csv", csv_path, "write the results as CSV");
  std::string calls_csv_path;
  load->add_option("--calls-csv", calls_csv_path,
                   "write every call of the windows as CSV (time, code, instance, the server's registration ms)");
  load->add_flag("!--no-progress", load_options.progress, "no live progress line");
  load->add_flag("--retry-on-server-lost", load_options.retry_on_server_lost,
                 "a call whose instance is lost is sent once more to another");
  load->add_option("--min-instances", connection.min_instances, "wait for this many ready instances first")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  AddRequestOptions(load, &settings);

  CLI::App* models = app.add_subcommand("models", "hot swap: list, load or roll back model versions");
  models->require_subcommand(1);
  std::string model_name;
  std::uint64_t model_version = 0;
  CLI::App* models_list = models->add_subcommand("list", "the repository's versions and their states");
  AddConnectionOptions(models_list, &connection);
  models_list->add_option("NAME", model_name, "model name (empty = the server's)");
  CLI::App* models_load = models->add_subcommand("load", "load, check and serve a version");
  AddConnectionOptions(models_load, &connection);
  models_load->add_option("NAME", model_name, "model name")->required();
  models_load->add_option("VERSION", model_version, "version (0 = the newest complete one)")->required();
  CLI::App* models_rollback = models->add_subcommand("rollback", "serve the version served before the last swap");
  AddConnectionOptions(models_rollback, &connection);
  models_rollback->add_option("NAME", model_name, "model name")->required();

  CLI11_PARSE(app, argc, argv);
  if (models->parsed()) {
    if (models_list->parsed()) return Models(connection, msg::MODEL_LIST, model_name, 0);
    if (models_load->parsed()) return Models(connection, msg::MODEL_LOAD, model_name, model_version);
    return Models(connection, msg::MODEL_ROLLBACK, model_name, 0);
  }
  if (status->parsed()) return PrintStatus(connection);
  if (instances->parsed()) return PrintInstances(connection);
  if (denoise->parsed()) return Denoise(connection, gripper, scene, embedding, pose, width, settings, save_scene);
  if (load_options.concurrency.empty() && load_options.rates.empty()) load_options.concurrency = {1, 2, 4, 8, 16, 32, 64};
  return Load(connection, load_options, settings, episodes, copies, json_path, csv_path, calls_csv_path);
}
