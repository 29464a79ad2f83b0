// Integration-test helpers: adpro-server as a real child process on a private DDS domain
// and service name (FASTDDS.md: one domain per test process, wait for matching), and
// clients of it in the test process.
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/client/client.h"

extern char** environ;

namespace adpro::testing {

// A domain id of this process's own (0 and the demo's default stay untouched); the
// service name adds the pid, so even a collision of domains cannot cross-talk.
inline int TestDomain() { return 1 + static_cast<int>(getpid() % 200); }
inline std::string TestService(const std::string& test) { return "adpro_test_" + test + "_" + std::to_string(getpid()); }
inline std::string TestProfiles() { return std::string(ADPRO_TEST_SERVER_DIR) + "/data/udp_loopback.xml"; }

inline client::ClientOptions TestClientOptions(const std::string& service, const std::string& id = "") {
  client::ClientOptions o;
  o.domain_id = TestDomain();
  o.service = service;
  o.client_id = id;
  o.profiles_file = TestProfiles();
  o.participant_profile = "adpro_test";
  return o;
}

inline pid_t Spawn(const std::vector<std::string>& argv, const std::string& log_path) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

// A tool run to its end: exit code and what it printed (stdout and stderr).
struct ToolRun {
  int exit_code = -1;
  std::string output;
};
inline ToolRun RunTool(const std::vector<std::string>& argv) {
  static int runs = 0;
  const std::string log = ::testing::TempDir() + "/adpro_tool_" + std::to_string(getpid()) + "_" +
                          std::to_string(runs++) + ".out";
  std::filesystem::remove(log);
  const pid_t pid = Spawn(argv, log);
  int status = 0;
  if (pid > 0) waitpid(pid, &status, 0);
  std::ifstream in(log);
  ToolRun r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, std::string(std::istreambuf_iterator<char>(in), {})};
  std::filesystem::remove(log);
  return r;
}

// The engine section of a fleet test's instances: one core each (several instances and the
// test's clients share two cores), and a queue for every call a test has outstanding at once.
constexpr const char* kFleetEngineYaml = "  max_batch_size: 32\n  max_queue_size: 256\n  threads: 1\n";

class ServerProcess {
 public:
  // `engine_yaml`: extra lines of the engine section, e.g. "  max_batch_size: 1\n".
  // `instance`: the server_id (a fleet's instances each have their own, and their own folder).
  // `participant_profile`: empty = adpro_test for the test profiles, adpro_same_host otherwise.
  ServerProcess(const std::string& service, const std::string& engine_yaml = "", const std::string& extra_yaml = "",
                const std::string& profiles = "", const std::string& instance = "test-server",
                const std::string& participant_profile = "")
      : service_(service), instance_(instance) {
    dir_ = std::filesystem::temp_directory_path() /
           ("adpro_" + service + (instance == "test-server" ? std::string() : "_" + instance));
    std::filesystem::create_directories(dir_);
    config_ = (dir_ / "server.yaml").string();
    log_ = (dir_ / "server.log").string();
    const std::string profile =
        !participant_profile.empty() ? participant_profile : (profiles.empty() ? "adpro_test" : "adpro_same_host");
    std::ofstream(config_) << "server_id: " << instance << "\n"
                           << "log_level: info\n"
                           << "drain_timeout_ms: 5000\n"
                           << "dds:\n  domain_id: " << TestDomain() << "\n  service: " << service
                           << "\n  profiles_file: " << (profiles.empty() ? TestProfiles() : profiles)
                           << "\n  participant_profile: " << profile
                           << "\n  status_period_ms: 200\n"
                           << "model:\n  repository: " << ADPRO_MODELS_DIR << "\n  name: adp-reference\n"
                           << "engine:\n" << (engine_yaml.empty() ? "  max_batch_size: 32\n" : engine_yaml)
                           << extra_yaml;
  }
  // The config and log are removed with the process unless ADPRO_KEEP_TEST_LOGS is set.
  ~ServerProcess() {
    Kill(SIGKILL);
    if (std::getenv("ADPRO_KEEP_TEST_LOGS") == nullptr) {
      std::error_code ignored;
      std::filesystem::remove_all(dir_, ignored);
    }
  }

  // `extra_args` follow --config, e.g. {"--security", folder}; `launcher` comes before the
  // server, e.g. {"/usr/sbin/ip", "netns", "exec", ns} (which execs it: the pid stays the server's).
  bool Start(const std::vector<std::string>& extra_args = {}, const std::vector<std::string>& launcher = {}) {
    std::vector<std::string> argv = launcher;
    argv.insert(argv.end(), {ADPRO_SERVER_EXE, "--config", config_});
    argv.insert(argv.end(), extra_args.begin(), extra_args.end());
    pid_ = Spawn(argv, log_);
    return pid_ > 0;
  }
  // Sends `signal` and waits for the exit; returns the exit status (or -signal).
  int Kill(int signal) {
    if (pid_ <= 0) return 0;
    ::kill(pid_, signal);
    return Wait();
  }
  // The exit status (or -signal); of the last exit when Running() already saw it.
  int Wait() {
    if (pid_ > 0) {
      waitpid(pid_, &exit_status_, 0);
      pid_ = -1;
    }
    return WIFEXITED(exit_status_) ? WEXITSTATUS(exit_status_) : -WTERMSIG(exit_status_);
  }
  bool Running() {
    if (pid_ <= 0) return false;
    if (waitpid(pid_, &exit_status_, WNOHANG) == 0) return true;
    pid_ = -1;  // reaped: Wait() reports the status kept here
    return false;
  }
  std::string Log() const {
    std::ifstream in(log_);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  const std::string& service() const { return service_; }
  const std::string& instance() const { return instance_; }
  pid_t pid() const { return pid_; }
  const std::string& config_path() const { return config_; }

 private:
  std::string service_;
  std::string instance_;
  std::filesystem::path dir_;
  std::string config_, log_;
  pid_t pid_ = -1;
  int exit_status_ = 0;
};

}  // namespace adpro::testing
