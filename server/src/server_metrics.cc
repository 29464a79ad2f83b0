#include "server_metrics.h"

#include <exception>
#include <iterator>
#include <mutex>
#include <utility>
#include <vector>

#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/histogram.h>
#include <prometheus/metric_family.h>
#include <prometheus/registry.h>

#include "denoise_service.h"

namespace adpro::server {
namespace {

using prometheus::ClientMetric;
using prometheus::Histogram;
using prometheus::MetricFamily;
using prometheus::MetricType;

// Seconds, from the 1 ms of a cached registration to the 10 s default deadline.
const Histogram::BucketBoundaries kSecondsBuckets = {0.001, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1,
                                                     0.15,  0.2,    0.3,   0.5,  0.75, 1.0,  2.0,  5.0,   10.0};
const Histogram::BucketBoundaries kBatchBuckets = {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024};
const Histogram::BucketBoundaries kFitnessBuckets = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};

MetricFamily Family(const char* name, const char* help, MetricType type) {
  MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = type;
  return f;
}

ClientMetric Value(MetricType type, double value, std::vector<ClientMetric::Label> labels = {}) {
  ClientMetric m;
  m.label = std::move(labels);
  if (type == MetricType::Counter) m.counter.value = value;
  else m.gauge.value = value;
  return m;
}

MetricFamily Single(const char* name, const char* help, MetricType type, double value) {
  MetricFamily f = Family(name, help, type);
  f.metric.push_back(Value(type, value));
  return f;
}

Histogram& SingleHistogram(prometheus::Registry& registry, const char* name, const char* help,
                           const Histogram::BucketBoundaries& buckets) {
  return prometheus::BuildHistogram().Name(name).Help(help).Register(registry).Add({}, buckets);
}

// One counter per value of an outcome enum, labelled outcome="<name>", stored by the value.
template <typename Outcome, std::size_t N>
void AddOutcomeCounters(prometheus::Registry& registry, const char* name, const char* help,
                        const Outcome (&outcomes)[N], const char* (*outcome_name)(Outcome),
                        prometheus::Counter* (&counters)[N]) {
  auto& family = prometheus::BuildCounter().Name(name).Help(help).Register(registry);
  for (Outcome outcome : outcomes) {
    counters[static_cast<std::size_t>(outcome)] = &family.Add({{"outcome", outcome_name(outcome)}});
  }
}

constexpr IncOutcome kIncOutcomes[] = {IncOutcome::kNotRequested, IncOutcome::kUsed, IncOutcome::kLowFitness,
                                       IncOutcome::kRegistrationFailed};
constexpr TwinChoiceOutcome kTwinChoiceOutcomes[] = {TwinChoiceOutcome::kNotProbed, TwinChoiceOutcome::kAgreed,
                                                     TwinChoiceOutcome::kKept, TwinChoiceOutcome::kSwitched,
                                                     TwinChoiceOutcome::kTurned, TwinChoiceOutcome::kProbeRefined};

}  // namespace

struct ServerMetrics::Histograms {
  explicit Histograms(prometheus::Registry& registry)
      : stage(prometheus::BuildHistogram()
                  .Name("adpro_request_stage_duration_seconds")
                  .Help("Time of one stage of a request answered OK: queue, registration, encode, denoise")
                  .Register(registry)),
        queue(stage.Add({{"stage", "queue"}}, kSecondsBuckets)),
        registration(stage.Add({{"stage", "registration"}}, kSecondsBuckets)),
        encode(stage.Add({{"stage", "encode"}}, kSecondsBuckets)),
        denoise(stage.Add({{"stage", "denoise"}}, kSecondsBuckets)),
        total(SingleHistogram(registry, "adpro_request_duration_seconds",
                              "Time from a request's arrival to its answer, for requests answered OK", kSecondsBuckets)),
        batch(SingleHistogram(registry, "adpro_batch_size", "Requests in one predictor step", kBatchBuckets)),
        fitness(SingleHistogram(registry, "adpro_registration_fitness",
                                "Fitness of the registration of requests that ran one (INC uses it at or above "
                                "policy.inc_min_fitness)",
                                kFitnessBuckets)) {
    // Every series from the start (rate() sees the first one), found once, not per request.
    AddOutcomeCounters(registry, "adpro_inc_total",
                       "Requests answered OK by how INC set their start: used, low_fitness, registration_failed, "
                       "not_requested",
                       kIncOutcomes, IncOutcomeName, inc);
    AddOutcomeCounters(registry, "adpro_twin_choice_total",
                       "Requests answered OK by what the twin choice's probe did: agreed with the registration, "
                       "kept it after a second search or a turn check, switched to the second answer, turned (the "
                       "answer refined from the half-turned one or from the probe's pose), probe_refined (the probe's "
                       "placement refined locally, no global registration), not_probed (no choice: off, or no "
                       "answer good enough to start from)",
                       kTwinChoiceOutcomes, TwinChoiceOutcomeName, twin);
  }
  prometheus::Family<Histogram>& stage;
  Histogram &queue, &registration, &encode, &denoise, &total, &batch, &fitness;
  prometheus::Counter* inc[std::size(kIncOutcomes)] = {};  // by IncOutcome
  prometheus::Counter* twin[std::size(kTwinChoiceOutcomes)] = {};  // by TwinChoiceOutcome
};

// The numbers the server keeps anyway, turned into metric families at each scrape.
class ServerMetrics::ScrapeTime final : public prometheus::Collectable {
 public:
  explicit ScrapeTime(std::string instance) : instance_(std::move(instance)) {}

  void SetSources(MetricsSources sources) {
    std::lock_guard<std::mutex> lock(mutex_);
    sources_ = std::move(sources);
  }

  std::vector<MetricFamily> Collect() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<MetricFamily> out;
    const MetricsSources& s = sources_;
    out.push_back(Single("adpro_ready", "1 while the server admits requests and says ready; 0 before and while draining",
                         MetricType::Gauge, s.ready && s.ready() ? 1 : 0));
    if (s.counters != nullptr) {
      const ServiceCounters& c = *s.counters;
      out.push_back(Single("adpro_requests_received_total", "Well-formed requests taken from the network",
                           MetricType::Counter, static_cast<double>(c.received.load())));
      MetricFamily replies = Family("adpro_requests_total", "Requests answered, by the status of the reply written",
                                    MetricType::Counter);
      const std::pair<const char*, std::uint64_t> by_status[] = {
          {"ok", c.ok.load()},
          {"invalid_argument", c.invalid_argument.load()},
          {"overloaded", c.overloaded.load()},
          {"deadline_exceeded", c.deadline_exceeded.load()},
          {"model_unavailable", c.model_unavailable.load()},
          {"internal", c.internal.load()}};
      for (const auto& [status, n] : by_status) {
        replies.metric.push_back(Value(MetricType::Counter, static_cast<double>(n), {{"status", status}}));
      }
      out.push_back(std::move(replies));
      out.push_back(Single("adpro_requests_dropped_total", "Admitted requests dropped because their client left",
                           MetricType::Counter, static_cast<double>(c.dropped.load())));
      out.push_back(Single("adpro_replies_undelivered_total",
                           "Replies that could not be delivered (the client's reader never matched, or the write failed)",
                           MetricType::Counter, static_cast<double>(c.undelivered.load())));
    }
    if (s.malformed != nullptr) {
      MetricFamily malformed = Family("adpro_malformed_total",
                                      "Malformed input dropped: samples that did not deserialize, datagrams that failed "
                                      "the RTPS check",
                                      MetricType::Counter);
      malformed.metric.push_back(
          Value(MetricType::Counter, static_cast<double>(s.malformed->samples()), {{"kind", "sample"}}));
      malformed.metric.push_back(
          Value(MetricType::Counter, static_cast<double>(s.malformed->datagrams()), {{"kind", "datagram"}}));
      out.push_back(std::move(malformed));
    }
    if (s.engine != nullptr) {
      const EngineLoad load = s.engine->Load();
      out.push_back(Single("adpro_queue_depth", "Admitted requests waiting for a registration worker or a batch slot",
                           MetricType::Gauge, static_cast<double>(load.queue_depth)));
      out.push_back(Single("adpro_requests_in_flight", "Admitted requests not yet completed (queued ones included)",
                           MetricType::Gauge, static_cast<double>(load.in_flight)));
      out.push_back(Single("adpro_batch_running", "Requests in the running batch now", MetricType::Gauge,
                           static_cast<double>(load.running)));
    }
    if (s.registry != nullptr) {
      MetricFamily info = Family("adpro_model_info", "The model version serving (value 1)", MetricType::Gauge);
      if (auto model = s.registry->Serving(s.model_name)) {
        info.metric.push_back(Value(MetricType::Gauge, 1,
                                    {{"server_id", instance_}, {"model", model->name},
                                     {"version", std::to_string(model->version)}}));
      }
      out.push_back(std::move(info));
    }
    if (s.models != nullptr) {
      out.push_back(Single("adpro_model_swaps_total", "Model versions made to serve since start (the first one included)", MetricType::Counter,
                           static_cast<double>(s.models->swaps())));
      out.push_back(Single("adpro_model_refused_versions_total",
                           "Model versions refused (incomplete, failed their checks, or failed to load)",
                           MetricType::Counter, static_cast<double>(s.models->refusals())));
    }
    if (s.matched_clients) {
      out.push_back(Single("adpro_dds_matched_clients", "Client reply readers the reply writer is matched with",
                           MetricType::Gauge, static_cast<double>(s.matched_clients())));
    }
    return out;
  }

 private:
  const std::string instance_;
  mutable std::mutex mutex_;  // guards sources_
  MetricsSources sources_;
};

StatusOr<std::unique_ptr<ServerMetrics>> ServerMetrics::Create(const MetricsConfig& config,
                                                               const std::string& instance) {
  std::unique_ptr<ServerMetrics> m(new ServerMetrics());
  m->registry_ = std::make_shared<prometheus::Registry>();
  m->histograms_ = std::make_unique<Histograms>(*m->registry_);
  m->scrape_time_ = std::make_shared<ScrapeTime>(instance);
  const std::string bind = config.address + ":" + std::to_string(config.port);
  try {
    // One thread: a scrape is rare and cheap, and the engine's cores are for requests.
    m->exposer_ = std::make_unique<prometheus::Exposer>(bind, 1);
  } catch (const std::exception& e) {
    return FailedPrecondition("metrics: cannot listen on " + bind + ": " + e.what());
  }
  const std::vector<int> ports = m->exposer_->GetListeningPorts();
  m->port_ = ports.empty() ? config.port : ports.front();
  m->exposer_->RegisterCollectable(m->registry_);
  m->exposer_->RegisterCollectable(m->scrape_time_);
  return m;
}

ServerMetrics::~ServerMetrics() { exposer_.reset(); }

void ServerMetrics::Serve(MetricsSources sources) {
  scrape_time_->SetSources(std::move(sources));
  serving_ = true;
}

void ServerMetrics::ObserveResult(const ServeResult& result) {
  if (!serving_ || !result.status.ok()) return;
  Histograms& h = *histograms_;
  h.queue.Observe(result.timing.queue_ms / 1000);
  h.registration.Observe(result.timing.registration_ms / 1000);
  h.encode.Observe(result.timing.encode_ms / 1000);
  h.denoise.Observe(result.timing.denoise_ms / 1000);
  h.total.Observe(result.timing.total_ms / 1000);
  if (result.registration_ran) h.fitness.Observe(result.registration.fitness);
  h.inc[static_cast<std::size_t>(result.inc_outcome)]->Increment();
  h.twin[static_cast<std::size_t>(result.twin_choice)]->Increment();
}

void ServerMetrics::ObserveStep(std::size_t batch_size) {
  if (serving_) histograms_->batch.Observe(static_cast<double>(batch_size));
}

}  // namespace adpro::server
