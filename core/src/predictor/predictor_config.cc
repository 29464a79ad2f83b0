#include "adpro/predictor/predictor_config.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace adpro {
namespace {

using Json = nlohmann::json;

Status FieldError(const std::string& label, const std::string& field, const std::string& rule) {
  return InvalidArgument(label + ": field '" + field + "' " + rule);
}

Status ReadInt(const Json& j, const std::string& label, const char* field, int lo, int hi, int* out) {
  if (!j.contains(field)) return FieldError(label, field, "is missing");
  const Json& v = j.at(field);
  if (!v.is_number_integer()) return FieldError(label, field, "must be an integer");
  const auto value = v.get<std::int64_t>();
  if (value < lo || value > hi) {
    return FieldError(label, field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                        "], got " + std::to_string(value));
  }
  *out = static_cast<int>(value);
  return Status::Ok();
}

Status ReadDouble(const Json& j, const std::string& label, const std::string& field, double lo, double hi,
                  double* out) {
  if (!j.contains(field)) return FieldError(label, field, "is missing");
  const Json& v = j.at(field);
  if (!v.is_number()) return FieldError(label, field, "must be a number");
  const double value = v.get<double>();
  if (!std::isfinite(value) || value < lo || value > hi) {
    return FieldError(label, field, "must be finite and in [" + std::to_string(lo) + ", " +
                                        std::to_string(hi) + "]");
  }
  *out = value;
  return Status::Ok();
}

Status ReadVector3(const Json& j, const std::string& label, const std::string& field, Vector3* out) {
  if (!j.contains(field) || !j.at(field).is_array() || j.at(field).size() != 3) {
    return FieldError(label, field, "must be an array of 3 numbers");
  }
  for (int k = 0; k < 3; ++k) {
    const Json& v = j.at(field)[static_cast<std::size_t>(k)];
    if (!v.is_number() || !std::isfinite(v.get<double>())) {
      return FieldError(label, field, "must hold 3 finite numbers");
    }
    (*out)[k] = v.get<double>();
  }
  return Status::Ok();
}

std::map<std::string, std::vector<std::int64_t>>& Add(std::map<std::string, std::vector<std::int64_t>>& m,
                                                      const std::string& name, std::int64_t out,
                                                      std::int64_t in) {
  m[name + ".weight"] = {out, in};
  m[name + ".bias"] = {out};
  return m;
}

}  // namespace

std::map<std::string, std::vector<std::int64_t>> PredictorConfig::ExpectedTensors() const {
  std::map<std::string, std::vector<std::int64_t>> m;
  const std::int64_t c = dim;
  Add(m, "point1", point_hidden, 3);
  Add(m, "point2", point_dim, point_hidden);
  Add(m, "point3", c, point_dim);
  Add(m, "center1", c, 3);
  Add(m, "center2", c, c);
  m["token_type"] = {3, c};
  Add(m, "instruction_token", c, instruction_dim);
  if (proprioception) Add(m, "proprio_token", c, action_dim);
  const auto attention = [&](const std::string& prefix) {
    for (const char* p : {"q", "k", "v", "o"}) Add(m, prefix + ".attn." + p, c, c);
    Add(m, prefix + ".ffn1", ffn_dim, c);
    Add(m, prefix + ".ffn2", c, ffn_dim);
  };
  for (int i = 0; i < context_layers; ++i) {
    const std::string prefix = "context_layers." + std::to_string(i);
    m[prefix + ".norm1.weight"] = {c};
    m[prefix + ".norm1.bias"] = {c};
    m[prefix + ".norm2.weight"] = {c};
    m[prefix + ".norm2.bias"] = {c};
    attention(prefix);
  }
  m["context_norm.weight"] = {c};
  m["context_norm.bias"] = {c};
  Add(m, "instruction_cond", c, instruction_dim);
  Add(m, "time1", c, c);
  Add(m, "time2", c, c);
  Add(m, "action_in", c, action_dim);
  m["action_index"] = {horizon, c};
  for (int i = 0; i < step_layers; ++i) {
    const std::string prefix = "step_layers." + std::to_string(i);
    Add(m, prefix + ".modulation", 4 * c, c);
    attention(prefix);
  }
  m["out_norm.weight"] = {c};
  m["out_norm.bias"] = {c};
  Add(m, "eps_head", action_dim, c);
  Add(m, "width_head", 1, c);
  return m;
}

StatusOr<PredictorConfig> ParsePredictorConfig(const std::string& json_text, const std::string& label) {
  Json j;
  try {
    j = Json::parse(json_text);
  } catch (const Json::exception& e) {
    return InvalidArgument(label + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) return InvalidArgument(label + ": not a JSON object");
  PredictorConfig c;
  c.json = json_text;
  if (!j.contains("architecture") || !j.at("architecture").is_string()) {
    return FieldError(label, "architecture", "is missing or not a string");
  }
  c.architecture = j.at("architecture").get<std::string>();
  if (c.architecture != "adp-reference-v1") {
    return FieldError(label, "architecture", "must be 'adp-reference-v1', got '" + c.architecture + "'");
  }
  struct IntField { const char* name; int lo, hi; int* out; };
  const IntField ints[] = {
      {"scene_points", 16, 1 << 20, &c.scene_points}, {"gripper_points", 16, 1 << 20, &c.gripper_points},
      {"scene_groups", 1, 4096, &c.scene_groups},     {"gripper_groups", 1, 4096, &c.gripper_groups},
      {"scene_group_size", 1, 4096, &c.scene_group_size}, {"gripper_group_size", 1, 4096, &c.gripper_group_size},
      {"dim", 2, 4096, &c.dim},
      {"heads", 1, 64, &c.heads},                     {"ffn_dim", 1, 16384, &c.ffn_dim},
      {"context_layers", 0, 64, &c.context_layers},   {"step_layers", 1, 64, &c.step_layers},
      {"point_hidden", 1, 4096, &c.point_hidden},     {"point_dim", 1, 4096, &c.point_dim},
      {"instruction_dim", 1, 65536, &c.instruction_dim}, {"horizon", 1, 256, &c.horizon},
      {"action_dim", 9, 9, &c.action_dim}};
  for (const IntField& f : ints) {
    if (Status s = ReadInt(j, label, f.name, f.lo, f.hi, f.out); !s.ok()) return s;
  }
  if (c.dim % c.heads != 0) return FieldError(label, "heads", "must divide 'dim' (" + std::to_string(c.dim) + ")");
  if (c.dim % 2 != 0 || c.dim < 4) return FieldError(label, "dim", "must be even and >= 4 (sinusoidal embedding)");
  if (c.scene_points < c.scene_groups || c.scene_points < c.scene_group_size) {
    return FieldError(label, "scene_points", "must be >= scene_groups and >= scene_group_size");
  }
  if (c.gripper_points < c.gripper_groups || c.gripper_points < c.gripper_group_size) {
    return FieldError(label, "gripper_points", "must be >= gripper_groups and >= gripper_group_size");
  }
  if (Status s = ReadDouble(j, label, "local_scale", 1e-6, 1e6, &c.local_scale); !s.ok()) return s;
  if (Status s = ReadDouble(j, label, "width_scale_m", 1e-6, 10, &c.width_scale_m); !s.ok()) return s;
  if (j.contains("proprioception")) {
    if (!j.at("proprioception").is_boolean()) return FieldError(label, "proprioception", "must be a boolean");
    c.proprioception = j.at("proprioception").get<bool>();
  }
  if (j.contains("gripper_frame_origin_m") && !j.at("gripper_frame_origin_m").is_null()) {
    Vector3 origin;
    if (Status s = ReadVector3(j, label, "gripper_frame_origin_m", &origin); !s.ok()) return s;
    c.gripper_frame_origin_m = origin;
  }

  if (!j.contains("workspace") || !j.at("workspace").is_object()) return FieldError(label, "workspace", "is missing");
  if (Status s = ReadVector3(j.at("workspace"), label + " workspace", "min", &c.workspace.min_m); !s.ok()) return s;
  if (Status s = ReadVector3(j.at("workspace"), label + " workspace", "max", &c.workspace.max_m); !s.ok()) return s;
  if (Status s = c.workspace.Validate(); !s.ok()) {
    return FieldError(label, "workspace", "is invalid: " + s.message());
  }

  if (!j.contains("schedule") || !j.at("schedule").is_object()) return FieldError(label, "schedule", "is missing");
  const Json& sch = j.at("schedule");
  const std::string sl = label + " schedule";
  if (Status s = ReadInt(sch, sl, "num_train_timesteps", 2, 10000, &c.schedule.num_train_timesteps); !s.ok()) return s;
  if (!sch.contains("beta_schedule") || !sch.at("beta_schedule").is_string()) {
    return FieldError(sl, "beta_schedule", "is missing or not a string");
  }
  c.schedule.beta_schedule = sch.at("beta_schedule").get<std::string>();
  if (c.schedule.beta_schedule != "linear" && c.schedule.beta_schedule != "scaled_linear" &&
      c.schedule.beta_schedule != "squaredcos_cap_v2") {
    return FieldError(sl, "beta_schedule", "must be linear, scaled_linear or squaredcos_cap_v2");
  }
  if (Status s = ReadDouble(sch, sl, "beta_start", 0, 1, &c.schedule.beta_start); !s.ok()) return s;
  if (Status s = ReadDouble(sch, sl, "beta_end", 0, 1, &c.schedule.beta_end); !s.ok()) return s;
  if (!sch.contains("clip_sample") || !sch.at("clip_sample").is_boolean()) {
    return FieldError(sl, "clip_sample", "is missing or not a boolean");
  }
  c.schedule.clip_sample = sch.at("clip_sample").get<bool>();
  for (const auto& [field, expected, out] :
       {std::tuple<const char*, const char*, std::string*>{"prediction_type", "epsilon", &c.schedule.prediction_type},
        {"variance_type", "fixed_small", &c.schedule.variance_type}}) {
    if (!sch.contains(field) || !sch.at(field).is_string() || sch.at(field).get<std::string>() != expected) {
      return FieldError(sl, field, std::string("must be '") + expected + "'");
    }
    *out = expected;
  }
  return c;
}

StatusOr<PredictorConfig> ReadPredictorConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound(path + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  return ParsePredictorConfig(text.str(), path);
}

}  // namespace adpro
