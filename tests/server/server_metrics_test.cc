// The Prometheus endpoint of a real adpro-server process, scraped with curl after real
// requests over DDS: the counters and histograms must count exactly what was sent.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <cctype>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_requests.h"

namespace adpro::testing {
namespace {

using namespace std::chrono_literals;

// A TCP port free on loopback now (the kernel's pick); the server binds it a moment later.
int FreeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  return port;
}

std::string Scrape(int port) {
  const ToolRun run = RunTool({"/usr/bin/curl", "-sS", "--max-time", "10", "http://127.0.0.1:" + std::to_string(port) +
                                                                                "/metrics"});
  EXPECT_EQ(run.exit_code, 0) << run.output;
  return run.output;
}

// The value of the sample whose line starts with `series` (name and labels as the text
// format writes them) followed by a space.
std::optional<double> Sample(const std::string& text, const std::string& series) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return std::nullopt;
}

double Must(const std::string& text, const std::string& series) {
  const auto value = Sample(text, series);
  EXPECT_TRUE(value.has_value()) << "no sample " << series << " in:\n" << text;
  return value.value_or(-1);
}

// The words of `expr` that are adpro metric names: "adpro_" and what follows of [a-z_].
std::vector<std::string> AdproNames(const std::string& expr) {
  std::vector<std::string> names;
  for (std::size_t at = expr.find("adpro_"); at != std::string::npos; at = expr.find("adpro_", at)) {
    std::size_t end = at;
    while (end < expr.size() && (std::islower(static_cast<unsigned char>(expr[end])) || expr[end] == '_')) ++end;
    names.push_back(expr.substr(at, end - at));
    at = end;
  }
  return names;
}

std::string MetricsYaml(int port) { return "metrics:\n  port: " + std::to_string(port) + "\n"; }

// A server with metrics on a port free a moment ago; another process may take it before the
// server binds it (ctest -j), so a start that could not listen is retried on a new port.
struct MetricsServer {
  std::unique_ptr<ServerProcess> process;
  int port = -1;
};
MetricsServer StartMetricsServer(const std::string& service) {
  MetricsServer s;
  for (int attempt = 0; attempt < 5; ++attempt) {
    s.port = FreeLoopbackPort();
    s.process = std::make_unique<ServerProcess>(service, "", MetricsYaml(s.port));
    if (!s.process->Start()) break;
    // Up and listening, or gone because the port was taken.
    while (s.process->Running() && s.process->Log().find("metrics: http://") == std::string::npos) {
      std::this_thread::sleep_for(10ms);
    }
    if (s.process->Running()) return s;
    if (s.process->Log().find("metrics: cannot listen") == std::string::npos) break;  // another failure
  }
  ADD_FAILURE() << "no metrics server: " << (s.process ? s.process->Log() : std::string());
  return s;
}

// Scrapes until `ready` holds for the text (a reply may reach the client a moment before the
// server's counter of written replies moves), or 10 s passed; returns the last text.
template <typename Ready>
std::string ScrapeWhen(int port, Ready ready) {
  const auto until = std::chrono::steady_clock::now() + 10s;
  std::string text = Scrape(port);
  while (!ready(text) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(50ms);
    text = Scrape(port);
  }
  return text;
}

TEST(ServerMetricsTest, CountsEveryRequestAndObservesEveryStep) {
  MetricsServer started = StartMetricsServer(TestService("metrics"));
  ASSERT_TRUE(started.process && started.process->Running());
  ServerProcess& server = *started.process;
  const int port = started.port;
  std::string error;
  auto client = client::Client::Create(TestClientOptions(server.service()), &error);
  ASSERT_TRUE(client) << error;
  ASSERT_TRUE(client->WaitForServer(60s)) << server.Log();

  // Three answered OK one after another (every step a batch of one), one with INC, and one
  // the server refuses.
  unsigned steps = 0;
  std::string inc_outcome;  // what the INC request's reply says INC did
  for (int i = 0; i < 3; ++i) {
    const client::CallResult r = client->Denoise(TestRequest(i, 10 + i, /*inc=*/i == 0), 30s);
    ASSERT_EQ(r.code, client::CallCode::kOk) << r.message;
    ASSERT_EQ(r.reply.status(), msg::STATUS_OK) << r.reply.message();
    steps += r.reply.steps_run();
    if (i == 0) {
      const msg::RegistrationSummary& reg = r.reply.registration();
      inc_outcome = reg.used() ? "used"
                    : reg.message().find("fitness") != std::string::npos ? "low_fitness"
                                                                          : "registration_failed";
    }
  }
  const client::CallResult refused = client->Denoise(TestRequest(0, 1, false, /*steps=*/5000), 30s);
  ASSERT_EQ(refused.code, client::CallCode::kOk);
  ASSERT_EQ(refused.reply.status(), msg::STATUS_INVALID_ARGUMENT);

  const std::string text = ScrapeWhen(port, [](const std::string& t) {
    return Sample(t, "adpro_requests_total{status=\"ok\"}") == 3.0 &&
           Sample(t, "adpro_requests_total{status=\"invalid_argument\"}") == 1.0;
  });
  EXPECT_EQ(Must(text, "adpro_requests_received_total"), 4);
  EXPECT_EQ(Must(text, "adpro_requests_total{status=\"ok\"}"), 3);
  EXPECT_EQ(Must(text, "adpro_requests_total{status=\"invalid_argument\"}"), 1);
  EXPECT_EQ(Must(text, "adpro_requests_total{status=\"internal\"}"), 0);
  EXPECT_EQ(Must(text, "adpro_requests_dropped_total"), 0);
  EXPECT_EQ(Must(text, "adpro_replies_undelivered_total"), 0);
  // The histograms of the OK ones; the warm-up inference is not a client's and not counted.
  EXPECT_EQ(Must(text, "adpro_request_duration_seconds_count"), 3);
  EXPECT_GT(Must(text, "adpro_request_duration_seconds_sum"), 0);
  EXPECT_EQ(Must(text, "adpro_request_duration_seconds_bucket{le=\"+Inf\"}"), 3);
  for (const char* stage : {"queue", "registration", "encode", "denoise"}) {
    EXPECT_EQ(Must(text, std::string("adpro_request_stage_duration_seconds_count{stage=\"") + stage + "\"}"), 3)
        << stage;
  }
  for (const std::string outcome : {"used", "low_fitness", "registration_failed"}) {
    EXPECT_EQ(Must(text, "adpro_inc_total{outcome=\"" + outcome + "\"}"), outcome == inc_outcome ? 1 : 0) << outcome;
  }
  EXPECT_EQ(Must(text, "adpro_inc_total{outcome=\"not_requested\"}"), 2);
  // The twin choice probes the INC request only, when its registration is good enough to start from.
  double probed = 0;
  for (const std::string outcome : {"agreed", "kept", "switched", "turned", "probe_refined"}) {
    probed += Must(text, "adpro_twin_choice_total{outcome=\"" + outcome + "\"}");
  }
  EXPECT_EQ(probed, inc_outcome == "used" ? 1 : 0);
  EXPECT_EQ(Must(text, "adpro_twin_choice_total{outcome=\"not_probed\"}"), 3 - probed);
  // Only the INC request registered, if its registration produced an answer.
  EXPECT_EQ(Must(text, "adpro_registration_fitness_count"), inc_outcome == "registration_failed" ? 0 : 1);
  EXPECT_EQ(Must(text, "adpro_batch_size_count"), steps);
  EXPECT_EQ(Must(text, "adpro_batch_size_bucket{le=\"1\"}"), steps);
  EXPECT_EQ(Must(text, "adpro_batch_size_sum"), steps);
  EXPECT_EQ(Must(text, "adpro_ready"), 1);
  EXPECT_EQ(Must(text, "adpro_queue_depth"), 0);
  EXPECT_EQ(Must(text, "adpro_requests_in_flight"), 0);
  EXPECT_GE(Must(text, "adpro_dds_matched_clients"), 1);
  EXPECT_EQ(Must(text, "adpro_malformed_total{kind=\"sample\"}"), 0);
  EXPECT_EQ(Must(text, "adpro_model_swaps_total"), 1);  // the first version served counts
  EXPECT_EQ(Must(text, "adpro_model_info{server_id=\"test-server\",model=\"adp-reference\",version=\"1\"}"), 1);
  EXPECT_NE(text.find("# TYPE adpro_request_duration_seconds histogram"), std::string::npos);
  EXPECT_NE(text.find("# TYPE adpro_requests_total counter"), std::string::npos);

  // Every series the shipped Grafana dashboard queries is one this server exports.
  std::ifstream dashboard_file(std::string(ADPRO_DEPLOY_DIR) + "/grafana/adpro.json");
  const auto dashboard = nlohmann::json::parse(dashboard_file);
  std::size_t queried = 0;
  for (const auto& panel : dashboard.at("panels")) {
    for (const auto& target : panel.at("targets")) {
      const std::string expr = target.at("expr");
      for (const std::string& found : AdproNames(expr)) {
        std::string name = found;
        for (const char* suffix : {"_bucket", "_sum", "_count"}) {
          const std::string s(suffix);
          if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0 &&
              text.find("# TYPE " + name.substr(0, name.size() - s.size()) + " histogram") != std::string::npos) {
            name.resize(name.size() - s.size());
          }
        }
        EXPECT_NE(text.find("# TYPE " + name + " "), std::string::npos)
            << "panel '" << panel.at("title").get<std::string>() << "' queries " << name << ", which is not exported";
        ++queried;
      }
    }
  }
  EXPECT_GT(queried, 10u);

  client.reset();
  EXPECT_EQ(server.Kill(SIGTERM), 0) << server.Log();
}

TEST(ServerMetricsTest, APortInUseIsAStartupErrorNamingIt) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(listen(fd, 1), 0);
  ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const int port = ntohs(addr.sin_port);
  ServerProcess server(TestService("metrics_busy"), "", MetricsYaml(port));
  ASSERT_TRUE(server.Start());
  EXPECT_EQ(server.Wait(), 2);
  EXPECT_NE(server.Log().find("metrics: cannot listen on 127.0.0.1:" + std::to_string(port)), std::string::npos)
      << server.Log();
  close(fd);
}

}  // namespace
}  // namespace adpro::testing
