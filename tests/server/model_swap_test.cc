// Hot swap through a real adpro-server process: versions swapped in by polling, SIGHUP and
// the model-control topic while a client keeps it busy, with no failed request; a broken
// version refused while the old one serves; pinned versions; the `adpro models` CLI.
#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "episode_request.h"
#include "server_process.h"
#include "testing/model_versions.h"

namespace adpro::testing {
namespace {

namespace fs = std::filesystem;
using client::CallCode;
using client::CallResult;
using client::Client;
using namespace std::chrono_literals;

class ModelSwapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    repo_ = fs::temp_directory_path() / ("adpro_swap_repo_" + std::to_string(getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(repo_);
    fs::create_directories(repo_ / "adp-reference");
    AddVersion(1);
    auto episodes = client::MakeEpisodes(task::Split::kValidation, 1, 2);
    ASSERT_TRUE(episodes.ok());
    episodes_ = std::move(*episodes);
  }
  void TearDown() override { fs::remove_all(repo_); }

  void AddVersion(std::uint64_t v, bool broken = false) {
    PublishModelVersion(fs::path(ADPRO_MODELS_DIR) / "adp-reference/1", repo_ / "adp-reference", v,
                        [broken](const fs::path& tmp) {
                          // A truncated weights file: the loader must refuse it.
                          if (broken) fs::resize_file(tmp / "model.safetensors", fs::file_size(tmp / "model.safetensors") - 1000);
                        });
  }

  std::unique_ptr<ServerProcess> Start(const std::string& name, double poll_s) {
    auto server = std::make_unique<ServerProcess>(TestService(name), "  max_batch_size: 8\n", "");
    // Point the server at this test's repository.
    std::ifstream in(server->config_path());
    std::string text((std::istreambuf_iterator<char>(in)), {});
    const std::string from = std::string("repository: ") + ADPRO_MODELS_DIR;
    text.replace(text.find(from), from.size(), "repository: " + repo_.string() + "\n  poll_interval_s: " + std::to_string(poll_s));
    std::ofstream(server->config_path()) << text;
    EXPECT_TRUE(server->Start());
    return server;
  }

  msg::DenoiseRequest Request(std::uint64_t seed, std::uint64_t pin = 0) const {
    msg::DenoiseRequest r = client::RequestFromEpisode(episodes_[seed % episodes_.size()]);
    client::RequestSettings s;
    s.use_inc = false;
    s.steps = 10;
    s.seed = seed;
    s.model_version = pin;
    EXPECT_TRUE(client::ApplySettings(s, &r).ok());
    return r;
  }

  // Keeps `users` requests in flight until stopped; counts replies by version and failures.
  struct Load {
    std::atomic<bool> stop{false};
    std::atomic<int> failed{0}, ok{0};
    std::mutex mutex;
    std::set<std::uint64_t> versions;
    std::string first_failure;
    std::vector<std::thread> threads;
    void Run(Client& c, const ModelSwapTest& t, int users) {
      for (int u = 0; u < users; ++u) {
        threads.emplace_back([&, u] {
          for (std::uint64_t i = 1; !stop; ++i) {
            const CallResult r = c.Denoise(t.Request(i * 10 + static_cast<std::uint64_t>(u)), 30s);
            std::lock_guard<std::mutex> lock(mutex);
            if (r.code != CallCode::kOk || r.reply.status() != msg::STATUS_OK) {
              if (failed++ == 0) first_failure = r.code != CallCode::kOk ? r.message : r.reply.message();
            } else {
              ++ok;
              versions.insert(r.reply.model_version());
            }
          }
        });
      }
    }
    void Stop() {
      stop = true;
      for (auto& th : threads) th.join();
    }
    bool Saw(std::uint64_t v) {
      std::lock_guard<std::mutex> lock(mutex);
      return versions.count(v) > 0;
    }
  };

  std::uint64_t Serving(Client& c) {
    const auto r = c.ModelControl(msg::MODEL_LIST, "", 0, 10s);
    EXPECT_EQ(r.code, CallCode::kOk) << r.message;
    return r.reply.serving_version();
  }
  // Waits until the load has seen a reply from version v.
  static bool AwaitVersion(Load& load, std::uint64_t v) {
    for (int i = 0; i < 200 && !load.Saw(v); ++i) std::this_thread::sleep_for(50ms);
    return load.Saw(v);
  }

  fs::path repo_;
  std::vector<task::Episode> episodes_;
};

TEST_F(ModelSwapTest, SwapsUnderLoadBySighupAndControlWithNoFailedRequest) {
  auto server = Start("swap", /*poll_s=*/0);
  std::string error;
  auto c = Client::Create(TestClientOptions(server->service()), &error);
  ASSERT_TRUE(c && c->WaitForServer(60s)) << error << server->Log();
  Load load;
  load.Run(*c, *this, 4);
  ASSERT_TRUE(AwaitVersion(load, 1));

  AddVersion(2);
  ::kill(server->pid(), SIGHUP);  // trigger: the signal
  EXPECT_TRUE(AwaitVersion(load, 2)) << server->Log();

  AddVersion(3);
  auto loaded = c->ModelControl(msg::MODEL_LOAD, "adp-reference", 3, 30s);  // trigger: the control topic
  ASSERT_EQ(loaded.code, CallCode::kOk) << loaded.message;
  EXPECT_EQ(loaded.reply.status(), msg::STATUS_OK) << loaded.reply.message();
  EXPECT_EQ(loaded.reply.serving_version(), 3u);
  EXPECT_TRUE(AwaitVersion(load, 3));

  // A broken version is refused, with a reason, and 3 keeps serving.
  AddVersion(4, /*broken=*/true);
  auto refused = c->ModelControl(msg::MODEL_LOAD, "adp-reference", 4, 30s);
  ASSERT_EQ(refused.code, CallCode::kOk);
  EXPECT_NE(refused.reply.status(), msg::STATUS_OK);
  EXPECT_NE(refused.reply.message().find("truncated"), std::string::npos) << refused.reply.message();
  EXPECT_EQ(refused.reply.serving_version(), 3u);
  bool listed_refused = false;
  for (const auto& v : refused.reply.versions()) listed_refused |= v.version() == 4 && v.state() == msg::VERSION_REFUSED;
  EXPECT_TRUE(listed_refused);
  ::kill(server->pid(), SIGHUP);  // a rescan does not pick the broken one either
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(Serving(*c), 3u);

  // Rollback, then a pinned request on an older version.
  auto back = c->ModelControl(msg::MODEL_ROLLBACK, "adp-reference", 0, 30s);
  ASSERT_EQ(back.code, CallCode::kOk);
  EXPECT_EQ(back.reply.serving_version(), 2u) << back.reply.message();
  const CallResult pinned = c->Denoise(Request(5, /*pin=*/3), 30s);
  ASSERT_EQ(pinned.code, CallCode::kOk);
  EXPECT_EQ(pinned.reply.status(), msg::STATUS_OK) << pinned.reply.message();
  EXPECT_EQ(pinned.reply.model_version(), 3u);
  const CallResult missing = c->Denoise(Request(5, /*pin=*/42), 30s);
  EXPECT_EQ(missing.reply.status(), msg::STATUS_MODEL_UNAVAILABLE);

  load.Stop();
  EXPECT_EQ(load.failed.load(), 0) << load.first_failure;
  EXPECT_GT(load.ok.load(), 20);
  // The status topic says which version serves.
  msg::ServerStatus status;
  bool seen = false;
  for (int i = 0; i < 20 && !seen; ++i) seen = c->ReadStatus(&status, 1s) && status.model_version() == 2u;
  EXPECT_TRUE(seen);
  EXPECT_EQ(server->Kill(SIGTERM), 0);
}

TEST_F(ModelSwapTest, PollingPicksUpNewVersionsAndTheCliListsThem) {
  auto server = Start("poll", /*poll_s=*/0.2);
  std::string error;
  auto c = Client::Create(TestClientOptions(server->service()), &error);
  ASSERT_TRUE(c && c->WaitForServer(60s)) << error;
  Load load;
  load.Run(*c, *this, 2);
  AddVersion(2);
  EXPECT_TRUE(AwaitVersion(load, 2)) << server->Log();
  // The version a request runs on may be removed from disk: requests still finish.
  fs::remove_all(repo_ / "adp-reference" / "2");
  for (int i = 0; i < 100 && Serving(*c) != 1u; ++i) std::this_thread::sleep_for(50ms);
  EXPECT_EQ(Serving(*c), 1u) << "version 1 serves again once 2 is gone";
  load.Stop();
  EXPECT_EQ(load.failed.load(), 0) << load.first_failure;

  const std::string out = ::testing::TempDir() + "/adpro_models_list.json";
  const pid_t cli = Spawn({ADPRO_CLI_EXE, "models", "list", "--domain", std::to_string(TestDomain()), "--service",
                           server->service(), "--profiles", TestProfiles(), "--profile", "adpro_test"},
                          out);
  int rc = 0;
  waitpid(cli, &rc, 0);
  ASSERT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0);
  std::ifstream in(out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["serving_version"], 1);
  EXPECT_EQ(j["versions"][0]["state"], "SERVING");
  fs::remove(out);
}

}  // namespace
}  // namespace adpro::testing
