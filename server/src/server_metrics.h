// adpro-server's Prometheus metrics (docs/operations.md lists them), served by
// prometheus-cpp's exposer at http://<metrics.address>:<metrics.port>/metrics.
//
// Two kinds of numbers: what only a reply knows (the stage latencies, INC's outcome, the
// registration fitness) and what only a step knows (its batch size) are observed into
// histograms as they happen; what the server already counts (ServiceCounters, the malformed
// input, the engine's load, the model manager's swaps) is read at scrape time, so that no
// number is kept twice and the two views (status, metrics) can never disagree.
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "adpro/serving/inference_engine.h"
#include "adpro/serving/model_manager.h"
#include "adpro/serving/model_registry.h"
#include "adpro/status.h"
#include "adpro/wire/malformed_input.h"
#include "server_config.h"

namespace prometheus {
class Exposer;
class Registry;
class Collectable;
}  // namespace prometheus

namespace adpro::server {

struct ServiceCounters;

// What a scrape reads; every pointer must outlive the ServerMetrics.
struct MetricsSources {
  const ServiceCounters* counters = nullptr;
  const wire::MalformedInput* malformed = nullptr;
  const InferenceEngine* engine = nullptr;
  const ModelRegistry* registry = nullptr;
  const ModelManager* models = nullptr;
  std::string model_name;
  std::function<std::size_t()> matched_clients;  // reply readers matched now
  std::function<bool()> ready;
};

class ServerMetrics {
 public:
  // Listens at once; kFailedPrecondition when the address cannot be bound (a port in use).
  static StatusOr<std::unique_ptr<ServerMetrics>> Create(const MetricsConfig& config, const std::string& instance);
  ~ServerMetrics();
  ServerMetrics(const ServerMetrics&) = delete;
  ServerMetrics& operator=(const ServerMetrics&) = delete;

  // Starts the scrape-time numbers, and the histograms: what happens before (the warm-up
  // inference) is not a client's and is not observed.
  void Serve(MetricsSources sources);

  // Thread-safe. A result of a request (its reply is about to be written).
  void ObserveResult(const ServeResult& result);
  // Thread-safe. One predictor step of `batch_size` requests (the engine's on_step).
  void ObserveStep(std::size_t batch_size);

  int port() const { return port_; }  // the port it listens on

 private:
  struct Histograms;
  class ScrapeTime;
  ServerMetrics() = default;

  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<Histograms> histograms_;
  std::shared_ptr<ScrapeTime> scrape_time_;
  std::unique_ptr<prometheus::Exposer> exposer_;  // last: it stops serving first
  std::atomic<bool> serving_{false};
  int port_ = 0;
};

}  // namespace adpro::server
