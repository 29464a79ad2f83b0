// A fleet (docs/fleet.md): several adpro-server processes, each its own instance, and clients
// in this process that spread their calls over them and survive an instance's death.
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <fstream>
#include <future>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/client/client.h"
#include "server_process.h"
#include "test_requests.h"

namespace adpro::testing {
namespace {

using client::CallCode;
using client::CallOptions;
using client::CallResult;
using client::Client;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// The outcome of one call, and how many times its callback ran (must be once).
struct Outcome {
  std::atomic<int> callbacks{0};
  CallResult result;
  Clock::time_point done;
};

// Callers that keep `depth` calls outstanding each until stopped, recording every outcome.
class LoadRun {
 public:
  LoadRun(std::vector<Client*> clients, int depth, bool inc, std::vector<bool> retry)
      : clients_(std::move(clients)), depth_(depth), inc_(inc), retry_(std::move(retry)) {}
  ~LoadRun() { Stop(); }

  void Start() {
    for (std::size_t c = 0; c < clients_.size(); ++c) {
      for (int d = 0; d < depth_; ++d) threads_.emplace_back([this, c] { Loop(c); });
    }
  }
  void Stop() {
    stop_ = true;
    for (auto& t : threads_) t.join();
    threads_.clear();
  }
  // Outcomes so far (a snapshot of the pointers; each filled once its callback ran).
  std::vector<std::shared_ptr<Outcome>> Outcomes() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return outcomes_;
  }
  // OK replies from `instance` that completed after `since`.
  int OkFrom(const std::string& instance, Clock::time_point since) const {
    int n = 0;
    for (const auto& o : Outcomes()) {
      n += o->callbacks > 0 && o->result.code == CallCode::kOk && o->result.instance == instance && o->done > since;
    }
    return n;
  }

 private:
  void Loop(std::size_t c) {
    std::size_t i = 0;
    while (!stop_) {
      auto outcome = std::make_shared<Outcome>();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        outcomes_.push_back(outcome);
      }
      std::promise<void> finished;
      auto future = finished.get_future();
      // The server may take as long as the client waits (20 s): on a slow (sanitized) build
      // with two fleet tests sharing the cores, a call is answered late, not DEADLINE_EXCEEDED.
      msg::DenoiseRequest request = TestRequest(i % 8, 100 + i, inc_);
      request.options().deadline_ms(20'000);
      clients_[c]->DenoiseAsync(std::move(request), CallOptions{20s, retry_[c]},
                                [outcome, &finished](CallResult r) {
                                  outcome->result = std::move(r);
                                  outcome->done = Clock::now();
                                  if (outcome->callbacks++ == 0) finished.set_value();
                                });
      future.wait();
      ++i;
    }
  }

  std::vector<Client*> clients_;
  int depth_;
  bool inc_;
  std::vector<bool> retry_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<Outcome>> outcomes_;
};

class FleetTest : public ::testing::Test {
 protected:
  void StartFleet(const std::string& test, std::vector<std::string> names) {
    service_ = TestService(test);
    for (const auto& name : names) {
      servers_.push_back(std::make_unique<ServerProcess>(service_, kFleetEngineYaml, "", "", name));
      ASSERT_TRUE(servers_.back()->Start());
    }
  }
  std::unique_ptr<Client> Connect(const std::string& id) {
    std::string error;
    auto c = Client::Create(TestClientOptions(service_, id), &error);
    EXPECT_TRUE(c) << error;
    return c;
  }
  // `n` clients robot0.. that each see `instances` ready instances (fewer clients: one did not).
  std::vector<std::unique_ptr<Client>> ConnectAll(int n, std::size_t instances) {
    std::vector<std::unique_ptr<Client>> clients;
    for (int i = 0; i < n; ++i) {
      auto c = Connect("robot" + std::to_string(i));
      if (!c || !WaitForInstances(*c, instances)) break;
      clients.push_back(std::move(c));
    }
    return clients;
  }
  // Until `client` sees `n` ready instances with its writer and reader matched.
  static bool WaitForInstances(Client& client, std::size_t n, std::chrono::milliseconds bound = 60s) {
    const auto until = Clock::now() + bound;
    for (;;) {
      std::size_t ready = 0;
      for (const auto& i : client.Instances()) ready += i.alive && i.ready && i.matched;
      if (ready >= n) return true;
      if (Clock::now() >= until) return false;
      std::this_thread::sleep_for(20ms);
    }
  }
  // Until the status of `instance` that `client` holds satisfies `condition`.
  template <typename Condition>
  static bool WaitUntilStatus(Client& client, const std::string& instance, Condition condition,
                              std::chrono::milliseconds bound = 10s) {
    const auto until = Clock::now() + bound;
    for (;;) {
      for (const auto& i : client.Instances()) {
        if (i.name == instance && condition(i.status)) return true;
      }
      if (Clock::now() >= until) return false;
      std::this_thread::sleep_for(20ms);
    }
  }
  std::string Logs() const {
    std::string all;
    for (const auto& s : servers_) all += "--- " + s->instance() + "\n" + s->Log();
    return all;
  }
  ServerProcess& Server(const std::string& name) {
    for (auto& s : servers_) {
      if (s->instance() == name) return *s;
    }
    ADD_FAILURE() << "no server " << name;
    return *servers_.front();
  }

  std::string service_;
  std::vector<std::unique_ptr<ServerProcess>> servers_;
};

TEST_F(FleetTest, ThreeInstancesSixteenClientsEveryCallAnsweredOnceAndTheLoadSpread) {
  StartFleet("fleet_spread", {"alpha", "beta", "gamma"});
  std::vector<std::unique_ptr<Client>> clients = ConnectAll(16, 3);
  ASSERT_EQ(clients.size(), 16u) << Logs();

  constexpr int kCallsPerClient = 12;
  std::vector<std::shared_ptr<Outcome>> outcomes;
  std::vector<std::future<void>> finished;
  for (int c = 0; c < 16; ++c) {
    for (int i = 0; i < kCallsPerClient; ++i) {
      auto outcome = std::make_shared<Outcome>();
      auto promise = std::make_shared<std::promise<void>>();
      finished.push_back(promise->get_future());
      outcomes.push_back(outcome);
      clients[c]->DenoiseAsync(TestRequest(static_cast<std::size_t>(i % 8), 1 + c * 100 + i), 60s,
                               [outcome, promise](CallResult r) {
                                 outcome->result = std::move(r);
                                 if (outcome->callbacks++ == 0) promise->set_value();
                               });
    }
  }
  for (auto& f : finished) ASSERT_EQ(f.wait_for(120s), std::future_status::ready) << Logs();
  std::this_thread::sleep_for(200ms);  // a second callback would have run by now
  std::map<std::string, int> by_instance;
  for (const auto& o : outcomes) {
    EXPECT_EQ(o->callbacks.load(), 1);
    ASSERT_EQ(o->result.code, CallCode::kOk) << o->result.message;
    EXPECT_EQ(o->result.reply.status(), msg::STATUS_OK) << o->result.reply.message();
    EXPECT_EQ(o->result.attempts, 1);
    ++by_instance[o->result.instance];
  }
  const int total = 16 * kCallsPerClient;
  ASSERT_EQ(by_instance.size(), 3u);
  for (const auto& [name, n] : by_instance) {
    EXPECT_LE(n, 2 * total / 3) << name << " took more than twice its share";
    std::printf("instance %s: %d of %d calls\n", name.c_str(), n, total);
  }
  // And the servers agree: each received exactly what its replies say it answered.
  for (const auto& [name, n] : by_instance) {
    EXPECT_TRUE(WaitUntilStatus(*clients[0], name, [&](const msg::ServerStatus& s) {
      return s.counters().received() == static_cast<unsigned long long>(n) &&
             s.counters().ok() == static_cast<unsigned long long>(n);
    })) << name;
  }
}

// kill -9 of one instance while four clients keep two calls each outstanding on the fleet
// (registration on, so that calls are pending on every instance at the kill): every call
// pending on it ends within 2 s, with kServerLost naming it or, for the clients that opted
// in, OK from another instance; none is lost or answered twice; the other instances keep
// serving; the instance restarted under its name is used again.
TEST_F(FleetTest, KillNineOfAnInstanceEndsItsCallsWithinTwoSecondsAndARestartIsUsedAgain) {
  StartFleet("fleet_kill", {"alpha", "beta", "gamma"});
  std::vector<std::unique_ptr<Client>> clients = ConnectAll(4, 3);
  ASSERT_EQ(clients.size(), 4u) << Logs();
  const std::vector<bool> retry = {false, false, true, true};
  LoadRun run({clients[0].get(), clients[1].get(), clients[2].get(), clients[3].get()}, 2, /*inc=*/true, retry);
  run.Start();
  const auto started = Clock::now();
  while (run.OkFrom("beta", started) < 3 && Clock::now() - started < 60s) std::this_thread::sleep_for(20ms);
  ASSERT_GE(run.OkFrom("beta", started), 3) << Logs();

  Server("beta").Kill(SIGKILL);
  const auto killed = Clock::now();
  std::this_thread::sleep_for(3s);
  const auto after_loss = Clock::now();
  ASSERT_TRUE(Server("beta").Start());
  const auto restarted = Clock::now();
  while (run.OkFrom("beta", restarted) < 3 && Clock::now() - restarted < 60s) std::this_thread::sleep_for(20ms);
  run.Stop();

  EXPECT_GE(run.OkFrom("beta", restarted), 3) << "the restarted instance was not used again\n" << Logs();
  EXPECT_GE(run.OkFrom("alpha", after_loss) + run.OkFrom("gamma", after_loss), 5) << "the others stopped serving";
  int lost = 0, retried = 0;
  for (const auto& o : run.Outcomes()) {
    ASSERT_EQ(o->callbacks.load(), 1);
    const CallResult& r = o->result;
    const std::size_t client = std::stoul(r.reply.client_id().empty() ? "0" : r.reply.client_id().substr(5));
    if (r.code == CallCode::kServerLost) {
      ++lost;
      EXPECT_EQ(r.instance, "beta") << r.message;
      EXPECT_NE(r.message.find("'beta'"), std::string::npos) << r.message;
      EXPECT_LE(o->done - killed, 2s) << "a call pending on the killed instance ended late: " << r.message;
      continue;
    }
    ASSERT_EQ(r.code, CallCode::kOk) << client::CallCodeName(r.code) << ": " << r.message << "\n" << Logs();
    EXPECT_EQ(r.reply.status(), msg::STATUS_OK) << r.reply.message();
    if (r.attempts == 2) {
      ++retried;
      EXPECT_TRUE(retry[client]) << "a call of a client that did not opt in was retried";
      EXPECT_NE(r.instance, "beta");
      EXPECT_LE(o->done - killed, 20s);
    }
  }
  // Both kinds of client had calls on beta at the kill (two each, spread over three).
  EXPECT_GE(lost + retried, 1);
  std::printf("at the kill: %d calls ended with kServerLost, %d were retried elsewhere and answered\n", lost, retried);
}

// SIGTERM of one instance under load: it says not ready, finishes what it has, and the
// clients move away: not one call fails.
TEST_F(FleetTest, SigtermOfAnInstanceUnderLoadFailsNoCall) {
  StartFleet("fleet_sigterm", {"alpha", "beta", "gamma"});
  std::vector<std::unique_ptr<Client>> clients = ConnectAll(4, 3);
  ASSERT_EQ(clients.size(), 4u) << Logs();
  LoadRun run({clients[0].get(), clients[1].get(), clients[2].get(), clients[3].get()}, 2, /*inc=*/true,
              {false, false, false, false});
  run.Start();
  const auto started = Clock::now();
  while (run.OkFrom("gamma", started) < 3 && Clock::now() - started < 60s) std::this_thread::sleep_for(20ms);
  ASSERT_GE(run.OkFrom("gamma", started), 3) << Logs();
  EXPECT_EQ(Server("gamma").Kill(SIGTERM), 0) << Server("gamma").Log();
  const auto stopped = Clock::now();
  std::this_thread::sleep_for(1s);
  run.Stop();
  EXPECT_GE(run.OkFrom("alpha", stopped) + run.OkFrom("beta", stopped), 3);
  EXPECT_EQ(run.OkFrom("gamma", stopped), 0);
  for (const auto& o : run.Outcomes()) {
    ASSERT_EQ(o->callbacks.load(), 1);
    EXPECT_EQ(o->result.code, CallCode::kOk) << client::CallCodeName(o->result.code) << ": " << o->result.message;
    EXPECT_EQ(o->result.reply.status(), msg::STATUS_OK) << o->result.reply.message() << "\n" << Server("gamma").Log();
  }
  const std::string log = Server("gamma").Log();
  EXPECT_NE(log.find("publishing ready = false"), std::string::npos) << log;
}

}  // namespace
}  // namespace adpro::testing

namespace adpro::testing {
namespace {

// The shipped Discovery Server profile (lan.xml, adpro_discovery_client), pointed at a
// discovery server of this test's own on loopback (its port from the pid) and kept on loopback.
std::string DiscoveryProfileCopy(int port) {
  std::ifstream in(std::string(ADPRO_DEPLOY_DIR) + "/fastdds/lan.xml");
  std::string xml((std::istreambuf_iterator<char>(in)), {});
  const auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = xml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) xml.replace(at, from.size(), to);
  };
  replace("<port>11811</port>", "<port>" + std::to_string(port) + "</port>");
  replace("<type>UDPv4</type>", "<type>UDPv4</type><interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>");
  const std::string path = ::testing::TempDir() + "/adpro_discovery_" + std::to_string(getpid()) + ".xml";
  std::ofstream(path) << xml;
  return path;
}

TEST_F(FleetTest, ThroughADiscoveryServerTheFleetServesAndAKilledInstanceIsLost) {
  const int port = 21000 + static_cast<int>(getpid() % 20000);
  const std::string profiles = DiscoveryProfileCopy(port);
  const std::string discovery_log = ::testing::TempDir() + "/adpro_discovery_" + std::to_string(getpid()) + ".log";
  // The server binary itself, not the `fastdds discovery` wrapper: that one is a Python
  // script whose child outlives a SIGTERM to it (a discovery server left after every run).
  const pid_t discovery = Spawn(
      {"/usr/bin/fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port)}, discovery_log);
  ASSERT_GT(discovery, 0);
  struct Reap {
    pid_t pid;
    ~Reap() {
      ::kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
  } reap{discovery};

  service_ = TestService("fleet_discovery");
  for (const std::string name : {"alpha", "beta"}) {
    servers_.push_back(
        std::make_unique<ServerProcess>(service_, kFleetEngineYaml, "", profiles, name, "adpro_discovery_client"));
    ASSERT_TRUE(servers_.back()->Start());
  }
  std::vector<std::unique_ptr<Client>> clients;
  for (int i = 0; i < 2; ++i) {
    client::ClientOptions o = TestClientOptions(service_, "robot" + std::to_string(i));
    o.profiles_file = profiles;
    o.participant_profile = "adpro_discovery_client";
    std::string error;
    clients.push_back(Client::Create(o, &error));
    ASSERT_TRUE(clients.back()) << error;
  }
  for (auto& c : clients) ASSERT_TRUE(WaitForInstances(*c, 2)) << Logs();
  LoadRun run({clients[0].get(), clients[1].get()}, 2, /*inc=*/true, {false, true});
  run.Start();
  const auto started = Clock::now();
  while ((run.OkFrom("alpha", started) < 3 || run.OkFrom("beta", started) < 3) && Clock::now() - started < 60s) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_GE(run.OkFrom("beta", started), 3) << Logs();
  ASSERT_GE(run.OkFrom("alpha", started), 3) << Logs();
  Server("beta").Kill(SIGKILL);
  const auto killed = Clock::now();
  std::this_thread::sleep_for(2500ms);
  run.Stop();
  EXPECT_GE(run.OkFrom("alpha", killed + 2s), 1) << "alpha stopped serving";
  for (const auto& o : run.Outcomes()) {
    ASSERT_EQ(o->callbacks.load(), 1);
    if (o->result.code == CallCode::kServerLost) {
      EXPECT_EQ(o->result.instance, "beta");
      EXPECT_LE(o->done - killed, 2s) << o->result.message;
      continue;
    }
    EXPECT_EQ(o->result.code, CallCode::kOk) << client::CallCodeName(o->result.code) << ": " << o->result.message;
  }
}

}  // namespace
}  // namespace adpro::testing
