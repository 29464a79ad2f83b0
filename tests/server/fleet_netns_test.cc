// A fleet across hosts, as network namespaces made by this test (root only; skipped, saying
// so, without the privilege): two server instances in namespaces of their own, the robots'
// load generator (`adpro load`) in a third, all joined by veth pairs on a bridge, over UDP
// with the shipped LAN profile. No traffic leaves the namespaces: the test process's own
// participants are not used here, and every namespace is deleted at the end.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server_process.h"

namespace adpro::testing {
namespace {

using namespace std::chrono_literals;

constexpr const char* kIp = "/usr/sbin/ip";

// Three namespaces: a and b for the servers, c for the clients, on a bridge in c.
class Namespaces {
 public:
  Namespaces() {
    const std::string tag = std::to_string(getpid() % 100000);
    for (const char* n : {"a", "b", "c"}) names_.push_back("adpro_fleet_" + tag + "_" + n);
    for (const auto& n : names_) {
      if (!Run({kIp, "netns", "add", n})) return;
      created_.push_back(n);
    }
    const std::string& c = names_[2];
    ok_ = Run({kIp, "-n", c, "link", "add", "br0", "type", "bridge"}) && Run({kIp, "-n", c, "link", "set", "br0", "up"}) &&
          Run({kIp, "-n", c, "addr", "add", "10.232.0.3/24", "dev", "br0"}) &&
          Run({kIp, "-n", c, "route", "add", "224.0.0.0/4", "dev", "br0"});
    for (int i = 0; ok_ && i < 2; ++i) {
      const std::string& ns = names_[static_cast<std::size_t>(i)];
      const std::string outer = "fv" + tag + (i == 0 ? "a" : "b"), inner = "fw" + tag + (i == 0 ? "a" : "b");
      const std::string address = std::string("10.232.0.") + (i == 0 ? "1" : "2") + "/24";
      ok_ = Run({kIp, "link", "add", outer, "type", "veth", "peer", "name", inner}) &&
            Run({kIp, "link", "set", outer, "netns", ns}) && Run({kIp, "link", "set", inner, "netns", c}) &&
            Run({kIp, "-n", c, "link", "set", inner, "master", "br0"}) && Run({kIp, "-n", c, "link", "set", inner, "up"}) &&
            Run({kIp, "-n", ns, "addr", "add", address, "dev", outer}) && Run({kIp, "-n", ns, "link", "set", outer, "up"}) &&
            Run({kIp, "-n", ns, "route", "add", "224.0.0.0/4", "dev", outer});
    }
    for (const auto& n : created_) ok_ = ok_ && Run({kIp, "-n", n, "link", "set", "lo", "up"});
  }
  ~Namespaces() {
    for (const auto& n : created_) Run({kIp, "netns", "del", n});
  }
  bool ok() const { return ok_; }
  std::vector<std::string> Exec(std::size_t i) const { return {kIp, "netns", "exec", names_[i]}; }

 private:
  static bool Run(const std::vector<std::string>& argv) { return RunTool(argv).exit_code == 0; }
  std::vector<std::string> names_, created_;
  bool ok_ = false;
};

std::string LanProfiles() { return std::string(ADPRO_DEPLOY_DIR) + "/fastdds/lan.xml"; }

class FleetNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root): not run";
    namespaces_ = std::make_unique<Namespaces>();
    if (!namespaces_->ok()) GTEST_SKIP() << "could not make network namespaces here: not run";
    service_ = TestService("fleet_netns");
    for (std::size_t i = 0; i < 2; ++i) {
      servers_.push_back(std::make_unique<ServerProcess>(service_, kFleetEngineYaml, "", LanProfiles(),
                                                         i == 0 ? "alpha" : "beta", "adpro_lan"));
      ASSERT_TRUE(servers_.back()->Start({}, namespaces_->Exec(i)));
    }
  }
  void TearDown() override {
    servers_.clear();  // killed before their namespaces go
    namespaces_.reset();
  }
  // `adpro load` in the clients' namespace; its JSON, or null (with its output in `log`).
  std::vector<std::string> LoadCommand(const std::string& json, const std::string& extra_duration = "6") const {
    std::vector<std::string> argv = namespaces_->Exec(2);
    argv.insert(argv.end(), {ADPRO_CLI_EXE, "load", "--domain", std::to_string(TestDomain()), "--service", service_,
                             "--profiles", LanProfiles(), "--profile", "adpro_lan", "--min-instances", "2",
                             "--wait-ms", "60000", "--concurrency", "4", "--warmup", "1", "--duration", extra_duration,
                             "--episodes", "8", "--no-progress", "--retry-on-server-lost", "--json", json});
    return argv;
  }
  static nlohmann::json ReadJson(const std::string& path) {
    std::ifstream in(path);
    if (!in) return nullptr;
    return nlohmann::json::parse(in, nullptr, false);
  }
  std::string Logs() const {
    std::string all;
    for (const auto& s : servers_) all += "--- " + s->instance() + "\n" + s->Log();
    return all;
  }

  std::unique_ptr<Namespaces> namespaces_;
  std::string service_;
  std::vector<std::unique_ptr<ServerProcess>> servers_;
};

// Robots in one namespace, instances in two others: the load spreads over both, every call is
// answered; then beta is killed with -9 mid-run and not one call of a retrying client fails.
TEST_F(FleetNetnsTest, ClientsInAnotherNamespaceSpreadOverInstancesAndSurviveAKill) {
  const std::string json = ::testing::TempDir() + "/adpro_fleet_netns_" + std::to_string(getpid()) + ".json";
  const ToolRun spread = RunTool(LoadCommand(json, "3"));
  ASSERT_EQ(spread.exit_code, 0) << spread.output << Logs();
  nlohmann::json result = ReadJson(json);
  ASSERT_TRUE(result.is_object()) << spread.output;
  const auto& level = result["levels"][0];
  EXPECT_GT(level["sent"].get<int>(), 0);
  EXPECT_EQ(level["by_status"]["OK"].get<int>(), level["sent"].get<int>()) << level.dump(2);
  EXPECT_GT(level["ok_by_instance"].value("alpha", 0), 0) << level.dump(2);
  EXPECT_GT(level["ok_by_instance"].value("beta", 0), 0) << level.dump(2);

  // The same, and beta killed with -9 about four seconds in (matching, warm-up, then the
  // window): the calls pending on it are retried on alpha.
  std::filesystem::remove(json);
  const std::string log = ::testing::TempDir() + "/adpro_fleet_netns_" + std::to_string(getpid()) + ".out";
  const pid_t load = Spawn(LoadCommand(json, "8"), log);
  ASSERT_GT(load, 0);
  std::this_thread::sleep_for(4s);
  servers_[1]->Kill(SIGKILL);
  int status = 0;
  waitpid(load, &status, 0);
  std::ifstream out(log);
  const std::string output((std::istreambuf_iterator<char>(out)), {});
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << output << Logs();
  result = ReadJson(json);
  ASSERT_TRUE(result.is_object()) << output;
  const auto& killed = result["levels"][0];
  EXPECT_EQ(killed["server_lost"].get<int>(), 0) << killed.dump(2);
  EXPECT_EQ(killed["timed_out"].get<int>(), 0) << killed.dump(2);
  EXPECT_EQ(killed["by_status"]["OK"].get<int>(), killed["sent"].get<int>()) << killed.dump(2);
  EXPECT_GT(killed["ok_by_instance"].value("alpha", 0), 0) << killed.dump(2);
  std::printf("after the kill: %d calls retried on another instance, %d OK in all\n", killed["retried"].get<int>(),
              killed["by_status"]["OK"].get<int>());
}

}  // namespace
}  // namespace adpro::testing
