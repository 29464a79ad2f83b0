#include "server_config.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "adpro/config/yaml_section.h"
#include "adpro/pipeline/policy_config.h"
#include "adpro/wire/service_entities.h"

namespace adpro::server {
namespace {

using config::YamlSection;

std::string Resolve(const std::string& path, const std::string& base_dir) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(base_dir) / path).lexically_normal().string();
}

#define ADPRO_TRY(expr)             \
  do {                              \
    if (Status s_ = (expr); !s_.ok()) return s_; \
  } while (0)

Status ReadSecuritySection(const YAML::Node& node, const std::string& base_dir, wire::SecurityFiles* files) {
  if (!node || node.IsNull()) return Status::Ok();
  YamlSection section(node, "dds.security.");
  std::string folder;
  ADPRO_TRY(section.Get("folder", &folder));
  wire::SecurityFiles f;
  if (!folder.empty()) f = wire::SecurityFilesInFolder(Resolve(folder, base_dir));
  const std::pair<const char*, std::string*> keys[] = {
      {"identity_ca", &f.identity_ca},       {"identity_certificate", &f.identity_certificate},
      {"private_key", &f.private_key},       {"permissions_ca", &f.permissions_ca},
      {"governance", &f.governance},         {"permissions", &f.permissions},
      {"identity_crl", &f.identity_crl}};
  for (const auto& [key, value] : keys) {
    std::string given;
    ADPRO_TRY(section.Get(key, &given));
    if (!given.empty()) *value = Resolve(given, base_dir);
  }
  ADPRO_TRY(section.CheckUnknown());
  if (!f.enabled()) return InvalidArgument("dds.security: give a folder or the files (or leave the key out for plain DDS)");
  *files = std::move(f);
  return Status::Ok();
}

StatusOr<ServerConfig> ParseServerConfigUnchecked(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return InvalidArgument(std::string("config: not valid YAML: ") + e.what());
  }
  ServerConfig c;
  YamlSection top(root, "");
  ADPRO_TRY(top.Get("server_id", &c.server_id));
  ADPRO_TRY(top.Get("log_level", &c.log_level));
  ADPRO_TRY(top.Get("drain_timeout_ms", &c.drain_timeout_ms));
  ADPRO_TRY(top.Get("drain_notice_ms", &c.drain_notice_ms));
  ADPRO_TRY(top.Get("heap_arenas", &c.heap_arenas));

  YamlSection dds(top.Child("dds"), "dds.");
  ADPRO_TRY(dds.Get("domain_id", &c.dds.domain_id));
  ADPRO_TRY(dds.Get("service", &c.dds.service));
  ADPRO_TRY(dds.Get("profiles_file", &c.dds.profiles_file));
  ADPRO_TRY(dds.Get("participant_profile", &c.dds.participant_profile));
  ADPRO_TRY(dds.Get("reply_match_timeout_ms", &c.dds.reply_match_timeout_ms));
  ADPRO_TRY(dds.Get("status_period_ms", &c.dds.status_period_ms));
  ADPRO_TRY(dds.Get("echo_only", &c.dds.echo_only));
  ADPRO_TRY(dds.Get("max_sample_bytes", &c.dds.max_sample_bytes));
  ADPRO_TRY(dds.Get("serve_default_partition", &c.dds.serve_default_partition));
  ADPRO_TRY(ReadSecuritySection(dds.Child("security"), base_dir, &c.dds.security));
  ADPRO_TRY(dds.CheckUnknown());

  YamlSection model(top.Child("model"), "model.");
  ADPRO_TRY(model.Get("repository", &c.model.repository));
  ADPRO_TRY(model.Get("name", &c.model.name));
  ADPRO_TRY(model.Get("version", &c.model.version));
  ADPRO_TRY(model.Get("poll_interval_s", &c.model.poll_interval_s));
  ADPRO_TRY(model.CheckUnknown());

  YamlSection engine(top.Child("engine"), "engine.");
  ADPRO_TRY(engine.Get("max_batch_size", &c.engine.max_batch_size));
  ADPRO_TRY(engine.Get("max_queue_delay_ms", &c.engine.max_queue_delay_ms));
  ADPRO_TRY(engine.Get("wait_for_arrivals", &c.engine.wait_for_arrivals));
  ADPRO_TRY(engine.Get("max_queue_size", &c.engine.max_queue_size));
  ADPRO_TRY(engine.Get("threads", &c.engine.threads));
  ADPRO_TRY(engine.Get("registration_workers", &c.engine.registration_workers));
  ADPRO_TRY(engine.Get("step_threads", &c.engine.step_threads));
  ADPRO_TRY(engine.Get("default_deadline_ms", &c.engine.default_deadline_ms));
  ADPRO_TRY(engine.Get("max_deadline_ms", &c.engine.max_deadline_ms));
  ADPRO_TRY(engine.CheckUnknown());

  ADPRO_TRY(ReadPolicySection(top.Child("policy"), &c.policy));

  YamlSection metrics(top.Child("metrics"), "metrics.");
  ADPRO_TRY(metrics.Get("port", &c.metrics.port));
  ADPRO_TRY(metrics.Get("address", &c.metrics.address));
  ADPRO_TRY(metrics.CheckUnknown());
  ADPRO_TRY(top.CheckUnknown());

  if (c.model.repository.empty()) return InvalidArgument("model.repository: required");
  if (!c.server_id.empty()) {
    if (std::string error = wire::InstanceNameError(c.server_id); !error.empty()) {
      return InvalidArgument("server_id: " + error);
    }
  }
  if (!(c.drain_notice_ms >= 0 && c.drain_notice_ms <= 60000)) {
    return InvalidArgument("drain_notice_ms: must be in [0, 60000]");
  }
  if (c.model.name.empty()) return InvalidArgument("model.name: required");
  if (std::string error = wire::ServiceNameError(c.dds.service); !error.empty()) {
    return InvalidArgument("dds.service: " + error);
  }
  if (c.dds.max_sample_bytes < (64u << 10) || c.dds.max_sample_bytes > (256u << 20)) {
    return InvalidArgument("dds.max_sample_bytes: " + std::to_string(c.dds.max_sample_bytes) +
                           " is outside [65536, 268435456]");
  }
  if (c.dds.domain_id < 0 || c.dds.domain_id > 232) return InvalidArgument("dds.domain_id: must be in [0, 232]");
  if (!(c.dds.reply_match_timeout_ms >= 0 && c.dds.reply_match_timeout_ms <= 60000)) {
    return InvalidArgument("dds.reply_match_timeout_ms: must be in [0, 60000]");
  }
  if (!(c.dds.status_period_ms >= 10 && c.dds.status_period_ms <= 60000)) {
    return InvalidArgument("dds.status_period_ms: must be in [10, 60000]");
  }
  if (!(c.model.poll_interval_s >= 0)) return InvalidArgument("model.poll_interval_s: must be >= 0");
  if (!(c.drain_timeout_ms >= 0 && c.drain_timeout_ms <= 600000)) {
    return InvalidArgument("drain_timeout_ms: must be in [0, 600000]");
  }
  if (c.heap_arenas < -1 || c.heap_arenas > 1024) {
    return InvalidArgument("heap_arenas: " + std::to_string(c.heap_arenas) +
                           " is outside [-1, 1024] (0 = one per engine core, -1 = glibc's default)");
  }
  if (Status s = c.metrics.Validate(); !s.ok()) return s;
  if (Status s = c.engine.Validate(); !s.ok()) return InvalidArgument("engine." + s.message());
  if (Status s = c.policy.Validate(1000); !s.ok()) return InvalidArgument("policy: " + s.message());
  c.dds.profiles_file = Resolve(c.dds.profiles_file, base_dir);
  c.model.repository = Resolve(c.model.repository, base_dir);
  return c;
}

}  // namespace

Status MetricsConfig::Validate() const {
  if (port < 0 || port > 65535) {
    return InvalidArgument("metrics.port: " + std::to_string(port) + " is outside [0, 65535] (0 = off)");
  }
  if (enabled() && address.empty()) return InvalidArgument("metrics.address: required when metrics.port is set");
  return Status::Ok();
}

StatusOr<ServerConfig> ParseServerConfig(const std::string& yaml_text, const std::string& base_dir) {
  // yaml-cpp throws on more than reading values (a key that is itself a mapping, indexing a
  // scalar as a mapping): no config text may end the process.
  try {
    return ParseServerConfigUnchecked(yaml_text, base_dir);
  } catch (const YAML::Exception& e) {
    return InvalidArgument(std::string("config: ") + e.what());
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("config: ") + e.what());
  }
}

StatusOr<ServerConfig> ReadServerConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound("config: cannot open " + path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string base = std::filesystem::absolute(path).parent_path().string();
  return ParseServerConfig(text.str(), base);
}

}  // namespace adpro::server
