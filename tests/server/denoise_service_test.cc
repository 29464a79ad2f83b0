// adpro-server as a real process, clients in this one, a private domain and service name
// per test: the happy path, every malformed field, overload, deadlines, concurrent clients
// whose replies never cross, a client that crashes mid-request, a server restarted while a
// client waits, and a clean SIGTERM.
#include <atomic>
#include <cfloat>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <set>

#include <gtest/gtest.h>

#include "episode_request.h"
#include "scene_picture.h"
#include "server_process.h"
#include "test_requests.h"

namespace adpro::testing {
namespace {

// Slow requests for the tests that need work queued or in flight: INC from step 40, then 40
// DDPM steps (the served policy starts INC at 10, which refuses more than 10 steps).
constexpr char kSlowRequestsPolicy[] = "policy:\n  inc_start_step: 40\n";

using client::CallCode;
using client::CallResult;
using client::Client;
using namespace std::chrono_literals;

class DenoiseServiceTest : public ::testing::Test {
 protected:
  // A request for episode i: fast settings (no registration) unless asked otherwise.
  static msg::DenoiseRequest Request(std::size_t i, std::uint64_t seed, bool inc = false, unsigned steps = 0) {
    return TestRequest(i, seed, inc, steps);
  }

  std::unique_ptr<ServerProcess> StartServer(const std::string& name, const std::string& engine_yaml = "",
                                             const std::string& extra_yaml = "") {
    auto server = std::make_unique<ServerProcess>(TestService(name), engine_yaml, extra_yaml);
    EXPECT_TRUE(server->Start());
    return server;
  }

  std::unique_ptr<Client> Connect(const ServerProcess& server, const std::string& id = "") {
    std::string error;
    auto c = Client::Create(TestClientOptions(server.service(), id), &error);
    EXPECT_TRUE(c) << error;
    // The server opens its request topic only when ready (model loaded, warm-up done).
    EXPECT_TRUE(c && c->WaitForServer(60s)) << server.Log();
    return c;
  }
};

TEST_F(DenoiseServiceTest, HappyPathRepliesWithActionsModelAndTiming) {
  auto server = StartServer("happy");
  auto client = Connect(*server, "happy-client");
  ASSERT_TRUE(client);
  const CallResult r = client->Denoise(Request(0, 5, /*inc=*/true), 30s);
  ASSERT_EQ(r.code, CallCode::kOk) << r.message;
  EXPECT_EQ(r.reply.status(), msg::STATUS_OK) << r.reply.message();
  EXPECT_EQ(r.reply.client_id(), "happy-client");
  ASSERT_EQ(r.reply.actions().size(), 1u);
  const auto& q = r.reply.actions()[0].pose().orientation_xyzw();
  EXPECT_NEAR(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), 1.0, 1e-6);
  EXPECT_EQ(r.reply.model_name(), "adp-reference");
  EXPECT_EQ(r.reply.model_version(), 1u);
  EXPECT_EQ(r.reply.steps_run(), 3u);  // the server's default (deploy/server.yaml)
  EXPECT_GT(r.reply.timing_ms().registration(), 0.0f);
  EXPECT_GT(r.reply.timing_ms().total(), 0.0f);
  EXPECT_LE(r.reply.timing_ms().total(), r.latency_ms);
  // INC either ran (a fitness) or says why not.
  EXPECT_TRUE(r.reply.registration().fitness() > 0.0f || !r.reply.registration().message().empty());

  // The same seed gives the same action: the server is deterministic per request.
  const CallResult again = client->Denoise(Request(0, 5, true), 30s);
  ASSERT_EQ(again.code, CallCode::kOk);
  EXPECT_EQ(again.reply.actions()[0].pose().position(), r.reply.actions()[0].pose().position());

  msg::ServerStatus status;
  bool seen = false;
  for (int i = 0; i < 20 && !seen; ++i) {
    ASSERT_TRUE(client->ReadStatus(&status, 2s));
    seen = status.counters().ok() >= 2;
  }
  EXPECT_TRUE(seen);
  EXPECT_TRUE(status.ready());
  EXPECT_EQ(status.server_id(), "test-server");
  EXPECT_EQ(status.model_version(), 1u);
  EXPECT_GT(status.latency_ms().p50(), 0.0f);
  EXPECT_EQ(server->Kill(SIGTERM), 0) << server->Log();
}

struct Malformation {
  const char* name;
  std::function<void(msg::DenoiseRequest&)> apply;
  msg::StatusCode status;
  const char* field;  // must appear in the message
};

TEST_F(DenoiseServiceTest, EveryMalformedFieldGetsOneClearErrorAndTheServerStaysUp) {
  auto server = StartServer("malformed");
  auto client = Connect(*server);
  ASSERT_TRUE(client);
  const float nan = std::nanf("");
  const std::vector<Malformation> cases = {
      {"gripper not triples", [](auto& r) { r.gripper_cloud().pop_back(); }, msg::STATUS_INVALID_ARGUMENT, "gripper_cloud"},
      {"scene not triples", [](auto& r) { r.scene_cloud().push_back(1); }, msg::STATUS_INVALID_ARGUMENT, "scene_cloud"},
      {"empty gripper", [](auto& r) { r.gripper_cloud().clear(); }, msg::STATUS_INVALID_ARGUMENT, "gripper_cloud"},
      {"empty scene", [](auto& r) { r.scene_cloud().clear(); }, msg::STATUS_INVALID_ARGUMENT, "scene_cloud"},
      {"tiny scene", [](auto& r) { r.scene_cloud().resize(30); }, msg::STATUS_INVALID_ARGUMENT, "scene_cloud"},
      {"NaN gripper point", [nan](auto& r) { r.gripper_cloud()[4] = nan; }, msg::STATUS_INVALID_ARGUMENT, "gripper_cloud"},
      {"Inf scene point", [](auto& r) { r.scene_cloud()[7] = INFINITY; }, msg::STATUS_INVALID_ARGUMENT, "scene_cloud"},
      {"absurd coordinate", [](auto& r) { r.scene_cloud()[0] = 1e6f; }, msg::STATUS_INVALID_ARGUMENT, "scene_cloud"},
      {"embedding too short", [](auto& r) { r.instruction_embedding().resize(100); }, msg::STATUS_INVALID_ARGUMENT,
       "instruction_embedding"},
      {"embedding empty", [](auto& r) { r.instruction_embedding().clear(); }, msg::STATUS_INVALID_ARGUMENT,
       "instruction_embedding"},
      {"NaN embedding", [nan](auto& r) { r.instruction_embedding()[3] = nan; }, msg::STATUS_INVALID_ARGUMENT,
       "instruction_embedding"},
      {"zero tokens", [](auto& r) { r.instruction_tokens(0); }, msg::STATUS_INVALID_ARGUMENT, "instruction_tokens"},
      {"tokens do not divide", [](auto& r) { r.instruction_tokens(3); }, msg::STATUS_INVALID_ARGUMENT,
       "instruction_embedding"},
      {"quaternion not unit", [](auto& r) { r.gripper_pose().orientation_xyzw({0, 0, 0, 0.5}); },
       msg::STATUS_INVALID_ARGUMENT, "gripper_pose"},
      {"NaN quaternion", [nan](auto& r) { r.gripper_pose().orientation_xyzw({nan, 0, 0, 1}); },
       msg::STATUS_INVALID_ARGUMENT, "gripper_pose"},
      {"Inf position", [](auto& r) { r.gripper_pose().position()[1] = INFINITY; }, msg::STATUS_INVALID_ARGUMENT,
       "gripper_pose"},
      {"negative width", [](auto& r) { r.gripper_width(-0.1f); }, msg::STATUS_INVALID_ARGUMENT, "gripper_width"},
      {"NaN width", [nan](auto& r) { r.gripper_width(nan); }, msg::STATUS_INVALID_ARGUMENT, "gripper_width"},
      {"too many steps", [](auto& r) { r.options().num_steps(1000); }, msg::STATUS_INVALID_ARGUMENT, "num_steps"},
      {"steps beyond INC start", [](auto& r) { r.options().use_inc(true); r.options().num_steps(60); },
       msg::STATUS_INVALID_ARGUMENT, "num_steps"},
      {"unknown sampler", [](auto& r) { r.options().sampler(static_cast<msg::Sampler>(7)); },
       msg::STATUS_INVALID_ARGUMENT, "options.sampler"},
      {"unknown guidance", [](auto& r) { r.options().guidance(static_cast<msg::GuidanceVariant>(9)); },
       msg::STATUS_INVALID_ARGUMENT, "options.guidance"},
      {"huge deadline", [](auto& r) { r.options().deadline_ms(4'000'000'000u); }, msg::STATUS_INVALID_ARGUMENT,
       "deadline_ms"},
      {"unknown model", [](auto& r) { r.options().model_name("nope"); }, msg::STATUS_MODEL_UNAVAILABLE, "model_name"},
      // Values a hostile or broken client sends (issue #14): the request is at fault, so
      // INVALID_ARGUMENT with the field and its limit, never an INTERNAL after inference.
      {"FLT_MAX embedding", [](auto& r) { r.instruction_embedding()[5] = FLT_MAX; }, msg::STATUS_INVALID_ARGUMENT,
       "instruction_embedding: value 5"},
      {"1e20 embedding", [](auto& r) { for (auto& v : r.instruction_embedding()) v = -1e20f; },
       msg::STATUS_INVALID_ARGUMENT, "beyond the limit of +-1000"},
      {"1e30 position", [](auto& r) { r.gripper_pose().position()[2] = 1e30; }, msg::STATUS_INVALID_ARGUMENT,
       "gripper_pose.position: |z| = 1e+30 m, beyond the limit of 100 m"},
      {"DBL_MAX position", [](auto& r) { r.gripper_pose().position()[0] = DBL_MAX; }, msg::STATUS_INVALID_ARGUMENT,
       "gripper_pose.position"},
      {"num_steps 2^32-1", [](auto& r) { r.options().num_steps(4294967295u); }, msg::STATUS_INVALID_ARGUMENT,
       "options.num_steps: 4294967295 is outside [0, 1000]"},
      {"64 KiB model name", [](auto& r) { r.options().model_name(std::string(65536, 'm')); },
       msg::STATUS_INVALID_ARGUMENT, "options.model_name: 65536 characters exceed the limit of 256"},
      {"scene coordinate 1e30", [](auto& r) { r.scene_cloud()[2] = 1e30f; }, msg::STATUS_INVALID_ARGUMENT,
       "|z| = 1e+30 m, beyond the limit of 100 m"},
      {"unknown version", [](auto& r) { r.options().model_version(99); }, msg::STATUS_MODEL_UNAVAILABLE,
       "model_version"},
  };
  for (const auto& c : cases) {
    msg::DenoiseRequest r = Request(1, 3);
    c.apply(r);
    const CallResult result = client->Denoise(std::move(r), 10s);
    ASSERT_EQ(result.code, CallCode::kOk) << c.name << ": " << result.message;
    EXPECT_EQ(result.reply.status(), c.status) << c.name << ": " << result.reply.message();
    EXPECT_NE(result.reply.message().find(c.field), std::string::npos)
        << c.name << ": the message does not name " << c.field << ": " << result.reply.message();
    EXPECT_TRUE(result.reply.actions().empty()) << c.name;
    // Readable: nothing echoed whole, no 30-digit renderings of floats.
    EXPECT_LT(result.reply.message().size(), 300u) << c.name;
    EXPECT_EQ(result.reply.message().find("0000000000"), std::string::npos) << c.name << ": " << result.reply.message();
  }
  const CallResult fine = client->Denoise(Request(1, 3), 10s);
  ASSERT_EQ(fine.code, CallCode::kOk);
  EXPECT_EQ(fine.reply.status(), msg::STATUS_OK) << fine.reply.message();
  EXPECT_TRUE(server->Running());
  EXPECT_EQ(client->pending_calls(), 0u);
}

TEST_F(DenoiseServiceTest, OverloadAnswersEveryRequestOverloadedOrOk) {
  auto server = StartServer("overload", "  max_batch_size: 1\n  max_queue_size: 2\n");
  auto client = Connect(*server);
  ASSERT_TRUE(client);
  std::vector<std::future<CallResult>> calls;
  for (int i = 0; i < 40; ++i) calls.push_back(client->DenoiseFuture(Request(static_cast<std::size_t>(i), 1 + i, false, 50), 30s));
  int ok = 0, overloaded = 0;
  for (auto& f : calls) {
    const CallResult r = f.get();
    ASSERT_EQ(r.code, CallCode::kOk) << r.message;
    if (r.reply.status() == msg::STATUS_OK) {
      ++ok;
    } else if (r.reply.status() == msg::STATUS_OVERLOADED) {
      ++overloaded;
      EXPECT_NE(r.reply.message().find("queue"), std::string::npos);
    } else {
      ADD_FAILURE() << r.reply.message();
    }
  }
  EXPECT_EQ(ok + overloaded, 40);
  EXPECT_GT(overloaded, 0);
  EXPECT_GT(ok, 0);
}

TEST_F(DenoiseServiceTest, ExpiredDeadlinesAnswerDeadlineExceeded) {
  auto server = StartServer("deadline");
  auto client = Connect(*server);
  ASSERT_TRUE(client);
  msg::DenoiseRequest r = Request(2, 9, /*inc=*/true);
  r.options().deadline_ms(1);  // registration alone takes longer
  const CallResult result = client->Denoise(std::move(r), 10s);
  ASSERT_EQ(result.code, CallCode::kOk);
  EXPECT_EQ(result.reply.status(), msg::STATUS_DEADLINE_EXCEEDED) << result.reply.message();
  EXPECT_NE(result.reply.message().find("deadline"), std::string::npos);
  EXPECT_EQ(client->Denoise(Request(2, 9), 10s).reply.status(), msg::STATUS_OK);
}

TEST_F(DenoiseServiceTest, SixteenConcurrentClientsGetOnlyTheirOwnReplies) {
  auto server = StartServer("concurrent");
  // Reference answers, one request at a time.
  constexpr int kClients = 16, kCalls = 3;
  std::map<std::pair<int, int>, std::array<double, 3>> expected;
  {
    auto reference = Connect(*server, "reference");
    ASSERT_TRUE(reference);
    for (int c = 0; c < kClients; ++c) {
      for (int k = 0; k < kCalls; ++k) {
        const CallResult r = reference->Denoise(Request(static_cast<std::size_t>(c + k), 100 + c * 10 + k), 30s);
        ASSERT_EQ(r.code, CallCode::kOk);
        ASSERT_EQ(r.reply.status(), msg::STATUS_OK);
        expected[{c, k}] = r.reply.actions()[0].pose().position();
      }
    }
  }
  std::vector<std::unique_ptr<Client>> clients;
  for (int c = 0; c < kClients; ++c) clients.push_back(Connect(*server, "client-" + std::to_string(c)));
  std::atomic<int> max_batch{0}, wrong{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      std::vector<std::future<CallResult>> calls;
      for (int k = 0; k < kCalls; ++k) {
        calls.push_back(clients[static_cast<std::size_t>(c)]->DenoiseFuture(
            Request(static_cast<std::size_t>(c + k), 100 + c * 10 + k), 60s));
      }
      for (int k = 0; k < kCalls; ++k) {
        const CallResult r = calls[static_cast<std::size_t>(k)].get();
        if (r.code != CallCode::kOk || r.reply.status() != msg::STATUS_OK ||
            r.reply.client_id() != "client-" + std::to_string(c) ||
            r.reply.actions()[0].pose().position() != expected[{c, k}]) {
          ++wrong;
        }
        int seen = max_batch.load();
        while (static_cast<int>(r.reply.batch_size()) > seen && !max_batch.compare_exchange_weak(seen, static_cast<int>(r.reply.batch_size()))) {}
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(wrong.load(), 0) << "a reply went to the wrong call, or batching changed an answer";
  EXPECT_GT(max_batch.load(), 1) << "concurrent requests never shared a batch";
}

// The served policy chooses between look-alike objects as adpro-eval's does: on validation
// episode 7 with two twins (found with adpro-eval, twin_choice on and off, for the default
// model; model-dependent) the reply over DDS places the gripper on the instructed twin, and
// the same server with the choice off does not (the registration alone lands on the other
// twin and the guided steps do not leave it). The reply's note says
// that the model's probe made the choice (by the twin choice, or by the probe start that
// runs before it).
TEST_F(DenoiseServiceTest, TheServedPolicyPlacesOnTheInstructedTwin) {
  auto episodes = client::MakeEpisodes(task::Split::kValidation, 2, 1, 7);
  ASSERT_TRUE(episodes.ok()) << episodes.status().message();
  const task::Episode& episode = (*episodes)[0];
  msg::DenoiseRequest request = client::RequestFromEpisode(episode);
  client::RequestSettings settings;
  settings.seed = episode.seed + 1;  // as adpro-eval seeds it
  ASSERT_TRUE(client::ApplySettings(settings, &request).ok());
  double error_m[2] = {0, 0};
  for (const bool choice : {true, false}) {
    auto server = StartServer(choice ? "twin_on" : "twin_off", "",
                              choice ? "" : "policy:\n  twin_choice: false\n");
    auto client = Connect(*server, "twin");
    ASSERT_TRUE(client);
    const CallResult r = client->Denoise(request, 30s);
    ASSERT_EQ(r.code, CallCode::kOk) << r.message;
    ASSERT_EQ(r.reply.status(), msg::STATUS_OK) << r.reply.message();
    const auto pose = client::TargetActionPose(r.reply);
    ASSERT_TRUE(pose.ok()) << pose.status().message();
    error_m[choice ? 0 : 1] = task::EvaluatePlacement(episode, *pose).position_error_m;
    EXPECT_EQ(r.reply.registration().message().find("model's probe") != std::string::npos, choice)
        << r.reply.registration().message();
  }
  EXPECT_LT(error_m[0], 0.02) << "with the twin choice";
  EXPECT_GT(error_m[1], 0.04) << "without it: expected the other twin";
}

TEST_F(DenoiseServiceTest, AClientCrashingMidRequestLeavesTheServerServing) {
  auto server = StartServer("crash", "  max_batch_size: 4\n", kSlowRequestsPolicy);
  auto client = Connect(*server, "survivor");
  ASSERT_TRUE(client);
  const std::string log = ::testing::TempDir() + "/adpro_crash_client.log";
  const pid_t crasher = Spawn({ADPRO_CRASH_CLIENT_EXE, std::to_string(TestDomain()), server->service(), TestProfiles()}, log);
  ASSERT_GT(crasher, 0);
  int status = 0;
  waitpid(crasher, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the crash client did not crash as planned";
  // The survivor is served throughout, and the server forgets the crashed client's work.
  for (int i = 0; i < 5; ++i) {
    const CallResult r = client->Denoise(Request(static_cast<std::size_t>(i), 40 + i), 30s);
    ASSERT_EQ(r.code, CallCode::kOk) << r.message;
    EXPECT_EQ(r.reply.status(), msg::STATUS_OK);
  }
  msg::ServerStatus s;
  bool idle = false;
  for (int i = 0; i < 50 && !idle; ++i) {
    std::this_thread::sleep_for(200ms);
    idle = client->ReadStatus(&s, 1s) && s.in_flight() == 0 && s.queue_depth() == 0;
  }
  EXPECT_TRUE(idle) << "in flight " << s.in_flight() << ", queued " << s.queue_depth();
  EXPECT_TRUE(server->Running());

  // A client that leaves with work queued (its reply reader unmatches at once): the server
  // drops that work instead of computing answers nobody will read.
  {
    auto leaving = Connect(*server, "leaving");
    ASSERT_TRUE(leaving);
    // Enough INC requests that some are still held at a status snapshot (one per 200 ms)
    // however fast the engine answers them; the server's queue holds 64.
    for (int i = 0; i < 60; ++i) leaving->DenoiseAsync(Request(static_cast<std::size_t>(i), 60 + i, true, 40), 30s, [](CallResult) {});
    for (int i = 0; i < 100; ++i) {  // until the server holds some of it
      if (client->ReadStatus(&s, 1s) && s.in_flight() >= 5) break;
    }
    EXPECT_GE(s.in_flight(), 5u);
  }
  const CallResult after = client->Denoise(Request(1, 99), 30s);
  ASSERT_EQ(after.code, CallCode::kOk) << after.message;
  EXPECT_EQ(server->Kill(SIGTERM), 0);
  const std::string server_log = server->Log();
  const auto at = server_log.find(" dropped");
  ASSERT_NE(at, std::string::npos) << server_log;
  const auto start = server_log.rfind(", ", at);
  EXPECT_GT(std::stoi(server_log.substr(start + 2, at - start - 2)), 0) << "no queued work was dropped:\n" << server_log;
}

TEST_F(DenoiseServiceTest, AServerKilledWhileAClientWaitsIsReportedLostThenARestartServes) {
  const std::string service = TestService("restart");
  auto first = std::make_unique<ServerProcess>(service);
  ASSERT_TRUE(first->Start());
  auto client = Connect(*first, "patient");
  ASSERT_TRUE(client);
  auto waiting = client->DenoiseFuture(Request(0, 1, /*inc=*/true), 30s);
  first->Kill(SIGKILL);  // no reply can come now
  const auto killed = std::chrono::steady_clock::now();
  const CallResult lost = waiting.get();
  // Within 2 s (the status writer's liveliness), not at the call's 30 s timeout.
  EXPECT_LT(std::chrono::steady_clock::now() - killed, 2s);
  EXPECT_EQ(lost.code, CallCode::kServerLost) << client::CallCodeName(lost.code) << " " << lost.message;
  EXPECT_EQ(lost.instance, "test-server");
  EXPECT_NE(lost.message.find("'test-server'"), std::string::npos) << lost.message;
  EXPECT_EQ(client->pending_calls(), 0u);

  ServerProcess second(service);
  ASSERT_TRUE(second.Start());
  CallResult r;
  for (int attempt = 0; attempt < 30; ++attempt) {  // until the new server has matched
    r = client->Denoise(Request(0, 1), 3s);
    if (r.code == CallCode::kOk) break;
  }
  ASSERT_EQ(r.code, CallCode::kOk) << r.message << "\n" << second.Log();
  EXPECT_EQ(r.reply.status(), msg::STATUS_OK);
}

TEST_F(DenoiseServiceTest, NoServerIsACleanErrorNotAHang) {
  std::string error;
  auto client = Client::Create(TestClientOptions(TestService("nobody")), &error);
  ASSERT_TRUE(client) << error;
  const auto start = std::chrono::steady_clock::now();
  const CallResult r = client->Denoise(Request(0, 1), 300ms);
  EXPECT_EQ(r.code, CallCode::kNoServer);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
}

TEST_F(DenoiseServiceTest, SigtermDrainsInFlightWorkAndLeavesNoSharedMemory) {
  auto shm_files = [] {
    std::set<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator("/dev/shm")) names.insert(e.path().filename().string());
    return names;
  };
  const auto before = shm_files();
  ServerProcess server(TestService("sigterm"), "", kSlowRequestsPolicy,
                       std::string(ADPRO_DEPLOY_DIR) + "/fastdds/same_host.xml");
  ASSERT_TRUE(server.Start());
  {
    auto client = Connect(server);
    ASSERT_TRUE(client);
    std::vector<std::future<CallResult>> calls;
    // With registration: about 0.5 s of queued work for one worker.
    for (int i = 0; i < 6; ++i) calls.push_back(client->DenoiseFuture(Request(static_cast<std::size_t>(i), 7 + i, true, 40), 30s));
    // Until all six are admitted (in flight or answered), then SIGTERM.
    msg::ServerStatus status;
    for (int i = 0; i < 100; ++i) {
      if (client->ReadStatus(&status, 1s) && status.in_flight() + status.counters().ok() >= 6) break;
      std::this_thread::sleep_for(10ms);
    }
    ::kill(server.pid(), SIGTERM);
    for (auto& f : calls) {
      const CallResult r = f.get();
      ASSERT_EQ(r.code, CallCode::kOk) << "an admitted request lost its reply on SIGTERM: " << r.message;
      EXPECT_EQ(r.reply.status(), msg::STATUS_OK);
    }
    EXPECT_EQ(server.Wait(), 0) << server.Log();
  }
  // /dev/shm is shared with every test process that runs beside this one (ctest -j): a
  // segment that another live process has mapped is its own, and one that a process beside
  // us is just removing goes away within the wait. What the server left stays.
  const auto mapped_by_others = [] {
    std::set<std::string> names;
    const std::string self = std::to_string(::getpid());
    for (const auto& e : std::filesystem::directory_iterator("/proc")) {
      const std::string pid = e.path().filename().string();
      if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos || pid == self) continue;
      std::ifstream maps(e.path() / "maps");
      for (std::string line; std::getline(maps, line);) {
        const auto at = line.find("/dev/shm/");
        if (at != std::string::npos) names.insert(line.substr(at + 9));
      }
    }
    return names;
  };
  std::set<std::string> leftovers;
  for (int attempt = 0; attempt < 20; ++attempt) {
    leftovers.clear();
    const auto others = mapped_by_others();
    for (const auto& name : shm_files()) {
      if (before.count(name) == 0 && others.count(name) == 0) leftovers.insert(name);
    }
    if (leftovers.empty()) break;
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_TRUE(leftovers.empty()) << "left in /dev/shm: " << *leftovers.begin();
}

}  // namespace
}  // namespace adpro::testing
