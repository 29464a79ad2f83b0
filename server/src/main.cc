// adpro-server: loads the model, warms up, serves DenoiseRequests over DDS until SIGINT or
// SIGTERM, then drains and leaves no DDS resources behind.
#include <malloc.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <future>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include "adpro/logging.h"
#include "adpro/serving/model_manager.h"
#include "adpro/task/place_twin.h"
#include "adpro/wire/service_entities.h"
#include "denoise_service.h"
#include "heap_arenas.h"
#include "model_control_service.h"
#include "server_metrics.h"
#include "systemd_notifier.h"

namespace {

using namespace adpro;

std::string DefaultServerId() {
  char host[256] = {0};
  gethostname(host, sizeof(host) - 1);
  return std::string(host) + "-" + std::to_string(getpid());
}

// One full request through the engine on a synthetic place-twin episode (registration,
// encode, guided denoising): the server is ready only once this succeeded.
Status WarmUp(InferenceEngine& engine, const server::ServerConfig& config) {
  auto episode = task::GeneratePlaceTwin({}, 7);
  if (!episode.ok()) return episode.status();
  ServeRequest request;
  request.client_key = "warm-up";
  request.input = {episode->gripper, episode->scene, episode->instruction, episode->world_T_gripper_current,
                   episode->gripper_width_current_m};
  request.options = config.policy;
  request.options.seed = 1;
  request.deadline_ms = config.engine.max_deadline_ms;
  std::promise<ServeResult> promise;
  engine.Submit(std::move(request), [&promise](ServeResult r) { promise.set_value(std::move(r)); });
  ServeResult result = promise.get_future().get();
  if (!result.status.ok()) return result.status;
  spdlog::info("warm-up inference: {:.1f} ms ({} steps, registration {:.1f} ms, INC {})", result.timing.total_ms,
               result.steps_run, result.timing.registration_ms, result.inc_used ? "used" : result.inc_note);
  return Status::Ok();
}

// A steady footprint for a server that runs for months. Every request allocates and frees
// buffers of 0.1-10 MB (clouds, features, kd-trees) on several threads; glibc keeps what is
// freed inside the threads' heap arenas, where fragmentation kept RSS creeping up for
// minutes under load (+5% between minutes 1 and 3, 94.6 -> 99.1 MB). Giving the free pages
// back once a second keeps it flat (87-94 MB over the same run); a fixed mmap threshold did
// the same but cost registration 40% in page faults. Trimming only while no request was in
// flight let the registration slow down after about 11 minutes of load (47-53 -> 65-135
// ms, twice); trimming every second did not (docs/reliability.md, "Soak").
void ReturnFreeMemory() {
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

int Run(int argc, char** argv) {
  CLI::App app{"adpro-server: test-time adaptive diffusion policy over DDS"};
  std::string config_path;
  int domain = -1;
  std::string service, repository, log_level;
  app.add_option("--config", config_path, "server configuration (YAML), e.g. deploy/server.yaml")->required();
  app.add_option("--domain", domain, "DDS domain id (overrides dds.domain_id)")->check(CLI::Range(0, 232));
  app.add_option("--service", service, "service name: topics rq/<service>/denoiseRequest, ... (overrides dds.service)");
  app.add_option("--model-repository", repository, "model repository root (overrides model.repository)");
  app.add_option("--log-level", log_level, std::string("log level: ") + LogLevelNames());
  std::size_t max_batch = 0;
  bool echo_only = false;
  app.add_option("--max-batch-size", max_batch, "requests per predictor step (overrides engine.max_batch_size)")
      ->check(CLI::Range(1, 1024));
  std::string instance;
  app.add_option("--instance", instance,
                 "instance name in a fleet: the partition of its requests and replies (overrides server_id)");
  std::string security;
  app.add_option("--security", security,
                 "DDS Security: this server's folder made by deploy/security/adpro-pki enroll (overrides dds.security)");
  app.add_flag("--echo-only", echo_only, "benchmark B4's DDS floor: answer at once, do no work");
  int threads = -1;
  app.add_option("--threads", threads, "cores the engine spends (overrides engine.threads; 0 = the usable CPUs)")
      ->check(CLI::Range(0, 256));
  std::string profiles_file, participant_profile;
  app.add_option("--profiles", profiles_file, "Fast DDS XML profiles file (overrides dds.profiles_file)");
  app.add_option("--profile", participant_profile, "participant profile in it (overrides dds.participant_profile)");
  int metrics_port = -1;
  app.add_option("--metrics-port", metrics_port, "serve Prometheus metrics on this port (overrides metrics.port; 0 = off)")
      ->check(CLI::Range(0, 65535));
  CLI11_PARSE(app, argc, argv);

  // Signals go to sigtimedwait below, never to a random thread.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto config = server::ReadServerConfig(config_path);
  if (!config.ok()) {
    spdlog::error("{}", config.status().message());
    return 2;
  }
  if (domain >= 0) config->dds.domain_id = domain;
  if (!service.empty()) {
    if (std::string error = wire::ServiceNameError(service); !error.empty()) {
      spdlog::error("--service: {}", error);
      return 2;
    }
    config->dds.service = service;
  }
  if (!repository.empty()) config->model.repository = repository;
  if (!log_level.empty()) config->log_level = log_level;
  if (max_batch > 0) config->engine.max_batch_size = max_batch;
  if (threads >= 0) config->engine.threads = threads;
  if (echo_only) config->dds.echo_only = true;
  if (metrics_port >= 0) config->metrics.port = metrics_port;
  if (Status s = config->metrics.Validate(); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  if (!profiles_file.empty()) config->dds.profiles_file = profiles_file;
  if (!participant_profile.empty()) config->dds.participant_profile = participant_profile;
  if (!security.empty()) config->dds.security = wire::SecurityFilesInFolder(security);
  if (config->dds.security.enabled()) {
    // Before the model loads: a server with broken credentials must say so at once, and
    // never come up plain.
    if (std::string bad = wire::CheckSecurityFiles(config->dds.security); !bad.empty()) {
      spdlog::error("dds.{}", bad);
      return 2;
    }
    spdlog::info("dds: DDS Security on, identity {}", wire::CertificateSubject(config->dds.security.identity_certificate));
  }
  if (Status s = SetLogLevel(config->log_level); !s.ok()) {
    spdlog::error("log_level: {}", s.message());
    return 2;
  }
  if (!instance.empty()) config->server_id = instance;
  if (config->server_id.empty()) config->server_id = DefaultServerId();
  if (std::string error = wire::InstanceNameError(config->server_id); !error.empty()) {
    spdlog::error("{}: {}", instance.empty() ? "server_id" : "--instance", error);
    return 2;
  }

  server::LimitHeapArenas(config->heap_arenas, config->engine.threads);

  ModelRegistry registry({config->model.name});
  ModelManager models({config->model.repository, config->model.name, config->model.poll_interval_s}, &registry);
  if (auto served = models.LoadAndServe(config->model.version); !served.ok()) {
    spdlog::error("model {}: {}", config->model.name, served.status().message());
    return 1;
  }

  server::SystemdNotifier systemd;
  std::unique_ptr<server::ServerMetrics> metrics;
  if (config->metrics.enabled()) {
    auto created = server::ServerMetrics::Create(config->metrics, config->server_id);
    if (!created.ok()) {
      spdlog::error("{}", created.status().message());
      return 2;
    }
    metrics = std::move(*created);
    config->engine.on_step = [m = metrics.get()](std::size_t batch) { m->ObserveStep(batch); };
    spdlog::info("metrics: http://{}:{}/metrics", config->metrics.address, metrics->port());
  }
  if (systemd.watchdog_enabled()) {
    // The batcher's loop beats: a step that hangs, or a registration running past the
    // longest deadline, stops the pings, and systemd restarts the service.
    config->engine.heartbeat = [&systemd] { systemd.Alive(); };
    config->engine.heartbeat_period = systemd.alive_period();
    config->engine.heartbeat_prepare_limit = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double, std::milli>(config->engine.max_deadline_ms));
    spdlog::info("systemd: watchdog on: pings while the engine beats (every {} ms) and no registration runs "
                 "longer than engine.max_deadline_ms ({} ms)",
                 std::chrono::duration_cast<std::chrono::milliseconds>(systemd.alive_period()).count(),
                 config->engine.max_deadline_ms);
  }

  auto engine = InferenceEngine::Create(config->engine, &registry);
  if (!engine.ok()) {
    spdlog::error("engine: {}", engine.status().message());
    return 2;
  }
  server::DenoiseService::ResultObserver observe;
  if (metrics) observe = [m = metrics.get()](const ServeResult& r) { m->ObserveResult(r); };
  auto dds_service = server::DenoiseService::Create(*config, engine->get(), &registry, std::move(observe));
  if (!dds_service.ok()) {
    spdlog::error("{}", dds_service.status().message());
    return 1;
  }
  auto control = server::ModelControlService::Create(*config, (*dds_service)->participant(), &models,
                                                     (*dds_service)->malformed());
  if (!control.ok()) {
    spdlog::error("{}", control.status().message());
    return 1;
  }
  if (Status s = WarmUp(**engine, *config); !s.ok()) {
    spdlog::error("warm-up inference failed: {}", s.ToString());
    (*control)->Stop();
    (*dds_service)->Stop(std::chrono::milliseconds(0));
    return 1;
  }
  // Before the request topic opens: every request a client sends is in the histograms.
  if (metrics) {
    server::MetricsSources sources;
    sources.counters = &(*dds_service)->counters();
    sources.malformed = (*dds_service)->malformed().get();
    sources.engine = engine->get();
    sources.registry = &registry;
    sources.models = &models;
    sources.model_name = config->model.name;
    sources.matched_clients = [s = dds_service->get()] { return s->matched_clients(); };
    sources.ready = [s = dds_service->get()] { return s->ready(); };
    metrics->Serve(std::move(sources));
  }
  if (Status s = (*dds_service)->Start(); !s.ok()) {
    metrics.reset();  // its scrapes read the service
    spdlog::error("{}", s.message());
    return 1;
  }
  const EngineOptions engine_threads = config->engine.Resolved();
  spdlog::info("adpro-server {} ready: service '{}' on domain {}, max batch {}, queue {}, {} cores ({} registration "
               "workers, {} step threads)",
               config->server_id, config->dds.service, config->dds.domain_id, config->engine.max_batch_size,
               config->engine.max_queue_size, engine_threads.threads, engine_threads.registration_workers,
               engine_threads.step_threads);
  // `systemctl status` follows hot swaps: the line is said again whenever it changes.
  const auto serving_line = [&] {
    const auto serving = registry.Serving(config->model.name);
    return fmt::format("serving {} version {} as {} on domain {}", config->model.name, serving ? serving->version : 0,
                       config->server_id, config->dds.domain_id);
  };
  std::string status_line = serving_line();
  systemd.Ready(status_line);

  for (;;) {
    const timespec period{1, 0};
    const int signal_number = sigtimedwait(&signals, nullptr, &period);
    if (std::string now = serving_line(); now != status_line) {
      status_line = std::move(now);
      systemd.Status(status_line);
    }
    if (signal_number < 0) {
      ReturnFreeMemory();
      continue;
    }
    if (signal_number == SIGHUP) {
      spdlog::info("SIGHUP: rescanning the model repository {}", config->model.repository);
      models.RescanAsync();
      continue;
    }
    spdlog::info("{}: publishing ready = false, admitting for {} ms more, then draining (up to {} ms)",
                 signal_number == SIGINT ? "SIGINT" : "SIGTERM", config->drain_notice_ms, config->drain_timeout_ms);
    break;
  }
  // Not ready first, still serving: clients move their next calls to other instances while
  // what already reached this one is answered (docs/fleet.md, "Graceful stop").
  systemd.Stopping("draining");
  (*dds_service)->Unready();
  std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(config->drain_notice_ms));
  (*control)->Stop();
  (*dds_service)->Stop(std::chrono::milliseconds(static_cast<long>(config->drain_timeout_ms)));
  // Its scrapes read the services: it stops before they are destroyed.
  metrics.reset();
  const auto& c = (*dds_service)->counters();
  spdlog::info("model swaps: {}, refused versions: {}", models.swaps(), models.refusals());
  const auto& malformed = *(*dds_service)->malformed();
  spdlog::info(
      "stopped: {} received: {} ok, {} invalid, {} overloaded, {} deadline exceeded, {} model unavailable, {} internal, {} dropped "
      "(client left), {} undelivered; malformed: {} samples, {} datagrams",
      c.received.load(), c.ok.load(), c.invalid_argument.load(), c.overloaded.load(), c.deadline_exceeded.load(),
      c.model_unavailable.load(), c.internal.load(), c.dropped.load(), c.undelivered.load(), malformed.samples(),
      malformed.datagrams());
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
