// adpro-server's configuration: one YAML file (deploy/server.yaml is the default), read
// with yaml-cpp. Relative paths in it are relative to the file's own folder, so a config
// works from any working directory. Unknown keys are refused (a typo must not silently
// leave a default in place).
#pragma once
#include <cstdint>
#include <string>

#include "adpro/pipeline/policy.h"
#include "adpro/serving/inference_engine.h"
#include "adpro/status.h"
#include "adpro/wire/dds_security.h"

namespace adpro::server {

struct DdsConfig {
  int domain_id = 0;
  std::string service = "adpro";      // topics rq/<service>/denoiseRequest, ...
  std::string profiles_file;          // Fast DDS XML profiles; empty = built-in defaults
  std::string participant_profile;    // empty = the file's default profile
  double reply_match_timeout_ms = 1000;  // how long a reply waits for the client's reader to match
  double status_period_ms = 1000;
  // The largest sample the server accepts from the network (a request with its clouds):
  // larger DATA_FRAG announcements and samples are dropped as malformed. 32 MiB holds a
  // 2-million-point scene (24 MB) with a 500 000-point gripper cloud (6 MB).
  std::uint32_t max_sample_bytes = 32u << 20;
  // Benchmarks only (B4's DDS floor): answer every request at once with an empty OK reply,
  // no validation and no work.
  bool echo_only = false;
  // Requests and replies travel in the DDS partition named after the instance (server_id),
  // which is how a fleet's clients address one instance (docs/fleet.md). With this on, the
  // server also serves the default partition: clients that know nothing of partitions
  // (another vendor's, an older adpro) reach it, but every instance that has it on answers
  // them, so a fleet with such clients keeps it on one instance only.
  bool serve_default_partition = true;
  // DDS Security (docs/security.md): this participant's files. YAML `dds.security`:
  // `folder:` (what deploy/security/adpro-pki enroll made) and/or each file by its key
  // (identity_ca, identity_certificate, private_key, permissions_ca, governance, permissions,
  // identity_crl), a key overriding the folder's file. Absent: plain DDS.
  wire::SecurityFiles security;
};

struct ModelConfig {
  std::string repository;             // <repository>/<name>/<version>/{config.json, model.safetensors}
  std::string name = "adp-reference";
  std::uint64_t version = 0;          // 0 = the newest complete version
  double poll_interval_s = 0;         // > 0: look for new versions this often
};

// Prometheus metrics (docs/operations.md): served over HTTP at http://address:port/metrics.
struct MetricsConfig {
  int port = 0;                      // 0: no metrics endpoint
  // Where it listens. Loopback by default: the endpoint has no authentication, and it names
  // the model and the instance; "0.0.0.0" for a Prometheus on another host.
  std::string address = "127.0.0.1";
  bool enabled() const { return port > 0; }
  // kInvalidArgument naming the key and its limit (the YAML and --metrics-port alike).
  Status Validate() const;
};

struct ServerConfig {
  // The instance name (docs/fleet.md): 1-64 letters, digits, '_', '-', '.'; empty =
  // <hostname>-<pid>. Requests addressed to this name are this server's.
  std::string server_id;
  DdsConfig dds;
  ModelConfig model;
  EngineOptions engine;
  PolicyOptions policy;               // defaults for what a request leaves at 0
  MetricsConfig metrics;
  // SIGINT/SIGTERM: the server first publishes ready = false and goes on admitting for
  // drain_notice_ms, so that clients move their new calls elsewhere; then it stops
  // admitting and in-flight work may finish for drain_timeout_ms.
  double drain_notice_ms = 500;
  double drain_timeout_ms = 5000;
  std::string log_level = "info";
  // glibc's heap arenas (mallopt M_ARENA_MAX), set before any thread starts: -1 = glibc's
  // own default (8 per core), 0 = one per core the engine uses, N = N. Each arena keeps its
  // own high-water mark of freed memory, so fewer arenas hold less of it; why it is not the
  // default: docs/reliability.md, "Run 6".
  int heap_arenas = -1;
};

StatusOr<ServerConfig> ParseServerConfig(const std::string& yaml_text, const std::string& base_dir);
StatusOr<ServerConfig> ReadServerConfig(const std::string& path);

}  // namespace adpro::server
