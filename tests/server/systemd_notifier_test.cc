// adpro-server under a service manager, without systemd: the test is the manager. It binds
// the notify socket (an AF_UNIX datagram socket, as systemd does), starts the real server
// with $NOTIFY_SOCKET and $WATCHDOG_USEC, and reads what the server says: READY=1 only after
// the warm-up inference, WATCHDOG=1 while it serves, STOPPING=1 on SIGTERM.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server_process.h"
#include "systemd_notifier.h"

namespace adpro::testing {
namespace {

using namespace std::chrono_literals;

class NotifySocket {
 public:
  NotifySocket() {
    path_ = ::testing::TempDir() + "/adpro_notify_" + std::to_string(getpid()) + ".sock";
    std::filesystem::remove(path_);
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path_.copy(addr.sun_path, sizeof(addr.sun_path) - 1);
    bound_ = fd_ >= 0 && bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  }
  ~NotifySocket() {
    if (fd_ >= 0) close(fd_);
    std::filesystem::remove(path_);
  }
  bool bound() const { return bound_; }
  const std::string& path() const { return path_; }

  // The next datagram, or nothing within `timeout`.
  std::optional<std::string> Receive(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(timeout.count())) != 1) return std::nullopt;
    char buffer[4096];
    const ssize_t n = recv(fd_, buffer, sizeof(buffer), 0);
    if (n < 0) return std::nullopt;
    return std::string(buffer, static_cast<std::size_t>(n));
  }
  // Waits for a datagram holding `state` (a line, e.g. "READY=1"); every datagram read on
  // the way is appended to `seen`.
  bool AwaitState(const std::string& state, std::chrono::milliseconds timeout, std::vector<std::string>* seen) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      auto message = Receive(std::max(left, 1ms));
      if (!message) continue;
      seen->push_back(*message);
      if (HasLine(*message, state)) return true;
    }
    return false;
  }
  static bool HasLine(const std::string& message, const std::string& line) {
    return ("\n" + message + "\n").find("\n" + line + "\n") != std::string::npos;
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool bound_ = false;
};

// Starts `server` with the service manager's environment (set while no other thread of
// the test runs, and taken away again: only the child keeps it).
bool StartManaged(ServerProcess& server, const NotifySocket& socket, const std::string& watchdog_usec,
                  const std::vector<std::string>& args = {}) {
  setenv("NOTIFY_SOCKET", socket.path().c_str(), 1);
  setenv("WATCHDOG_USEC", watchdog_usec.c_str(), 1);
  const bool started = server.Start(args);
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  return started;
}

TEST(SystemdNotifierTest, ReadyAfterWarmUpWatchdogWhileServingStoppingOnSigterm) {
  NotifySocket socket;
  ASSERT_TRUE(socket.bound()) << socket.path();
  ServerProcess server(TestService("systemd"));
  ASSERT_TRUE(StartManaged(server, socket, "2000000"));  // WatchdogSec=2

  std::vector<std::string> seen;
  ASSERT_TRUE(socket.AwaitState("READY=1", 120s, &seen)) << server.Log();
  // READY=1 comes once the model is loaded and one full inference ran.
  const std::string log_at_ready = server.Log();
  EXPECT_NE(log_at_ready.find("warm-up inference:"), std::string::npos) << log_at_ready;
  EXPECT_NE(log_at_ready.find("ready: service"), std::string::npos) << log_at_ready;
  for (std::size_t i = 0; i + 1 < seen.size(); ++i) {
    EXPECT_FALSE(NotifySocket::HasLine(seen[i], "READY=1")) << "READY=1 twice";
  }
  EXPECT_NE(seen.back().find("STATUS=serving adp-reference version 1"), std::string::npos) << seen.back();

  // The server is really there for clients when it says so.
  std::string error;
  auto client = client::Client::Create(TestClientOptions(server.service()), &error);
  ASSERT_TRUE(client) << error;
  EXPECT_TRUE(client->WaitForServer(30s));
  client.reset();

  // Pings from the batcher's loop while it idles: several within a few watchdog periods.
  int pings = 0;
  for (int i = 0; i < 3; ++i) {
    seen.clear();
    if (socket.AwaitState("WATCHDOG=1", 10s, &seen)) ++pings;
  }
  EXPECT_EQ(pings, 3) << server.Log();

  ASSERT_TRUE(server.Running());
  kill(server.pid(), SIGTERM);
  seen.clear();
  EXPECT_TRUE(socket.AwaitState("STOPPING=1", 30s, &seen)) << server.Log();
  EXPECT_EQ(server.Wait(), 0) << server.Log();
}

TEST(SystemdNotifierTest, AServerThatCannotServeNeverSaysReady) {
  NotifySocket socket;
  ASSERT_TRUE(socket.bound());
  // The model loads and the watchdog starts; then the DDS participant cannot be made (no
  // such profile): the server exits before its warm-up, and must never have said READY=1.
  ServerProcess server(TestService("systemd_bad"));
  ASSERT_TRUE(StartManaged(server, socket, "2000000", {"--profile", "no_such_profile"}));
  EXPECT_EQ(server.Wait(), 1) << server.Log();
  EXPECT_NE(server.Log().find("no participant profile 'no_such_profile'"), std::string::npos) << server.Log();
  EXPECT_NE(server.Log().find("systemd: watchdog on"), std::string::npos) << server.Log();
  std::vector<std::string> seen;
  while (auto message = socket.Receive(0ms)) seen.push_back(*message);
  for (const auto& message : seen) EXPECT_FALSE(NotifySocket::HasLine(message, "READY=1")) << message;
}

// The watchdog's rule on its own, in this process: pings while the engine says it is alive,
// none once it has been silent for half of WatchdogSec.
TEST(SystemdNotifierTest, PingsOnlyWhileTheEngineBeats) {
  NotifySocket socket;
  ASSERT_TRUE(socket.bound());
  setenv("NOTIFY_SOCKET", socket.path().c_str(), 1);
  setenv("WATCHDOG_USEC", "400000", 1);  // WatchdogSec=0.4: a tick every 100 ms
  // sd_notify reads $NOTIFY_SOCKET at every call: it stays set until the notifier is gone.
  auto notifier = std::make_unique<server::SystemdNotifier>();
  ASSERT_TRUE(notifier->watchdog_enabled());
  EXPECT_EQ(notifier->alive_period(), std::chrono::microseconds(50000));

  EXPECT_FALSE(socket.Receive(500ms)) << "a ping before the engine ever beat";
  std::vector<std::string> seen;
  const auto until = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < until && seen.empty()) {
    notifier->Alive();
    if (auto message = socket.Receive(20ms)) seen.push_back(*message);
  }
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0], "WATCHDOG=1");

  // Silent: after half a period no ping may come (each tick sees a stale beat).
  std::this_thread::sleep_for(400ms);
  while (socket.Receive(0ms)) {
  }
  EXPECT_FALSE(socket.Receive(500ms)) << "a ping while the engine is silent";
  notifier.reset();  // joins its thread
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
}

}  // namespace
}  // namespace adpro::testing
