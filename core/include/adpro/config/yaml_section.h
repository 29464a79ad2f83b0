// Reads the keys of one YAML mapping into typed fields, refusing keys it was not asked
// for (a typo must not silently leave a default in place). Errors name the key's path
// ("policy.guidance_rate: ..."). Header-only; its users link yaml-cpp.
#pragma once
#include <set>
#include <string>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "adpro/status.h"

namespace adpro::config {

class YamlSection {
 public:
  // `path` prefixes every key in messages: "" for the top level, "policy." for a child.
  YamlSection(const YAML::Node& node, std::string path) : node_(node), path_(std::move(path)) {}

  // Leaves *out unchanged when the key is absent.
  template <typename T>
  Status Get(const char* key, T* out) {
    known_.insert(key);
    if (!node_ || !node_[key]) return Status::Ok();
    try {
      *out = node_[key].as<T>();
    } catch (const YAML::Exception&) {
      return InvalidArgument(path_ + key + ": cannot read '" + YAML::Dump(node_[key]) + "' as the expected type");
    }
    return Status::Ok();
  }

  YAML::Node Child(const char* key) {
    known_.insert(key);
    return node_ ? node_[key] : YAML::Node();
  }

  Status CheckUnknown() const {
    if (!node_) return Status::Ok();
    if (!node_.IsMap()) return InvalidArgument(path_ + ": expected a mapping");
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (known_.count(key) == 0) return InvalidArgument(path_ + key + ": unknown key");
    }
    return Status::Ok();
  }

 private:
  YAML::Node node_;
  std::string path_;
  std::set<std::string> known_;
};

}  // namespace adpro::config
