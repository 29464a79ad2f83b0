#include "reply_json.h"

#include <algorithm>

#include "adpro/geometry/rotation.h"

namespace adpro::client {

const char* WireStatusName(msg::StatusCode code) {
  switch (code) {
    case msg::STATUS_OK: return "OK";
    case msg::STATUS_INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case msg::STATUS_OVERLOADED: return "OVERLOADED";
    case msg::STATUS_DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case msg::STATUS_MODEL_UNAVAILABLE: return "MODEL_UNAVAILABLE";
    case msg::STATUS_INTERNAL: return "INTERNAL";
  }
  return "UNKNOWN";
}

nlohmann::json PoseJson(const msg::Pose& pose) {
  return {{"position", pose.position()}, {"orientation_xyzw", pose.orientation_xyzw()}};
}

nlohmann::json PoseJson(const Pose& pose) {
  return {{"position", {pose.position.x(), pose.position.y(), pose.position.z()}},
          {"orientation_xyzw", QuaternionToXyzw(pose.orientation)}};
}

nlohmann::json ReplyJson(const msg::DenoiseReply& r) {
  nlohmann::json actions = nlohmann::json::array();
  for (const auto& a : r.actions()) actions.push_back({{"pose", PoseJson(a.pose())}, {"gripper_width", a.gripper_width()}});
  const auto& reg = r.registration();
  const auto& t = r.timing_ms();
  return {{"client_id", r.client_id()},
          {"request_id", r.request_id()},
          {"status", WireStatusName(r.status())},
          {"message", r.message()},
          {"actions", actions},
          {"registration",
           {{"scene_T_gripper", PoseJson(reg.scene_T_gripper())},
            {"fitness", reg.fitness()},
            {"inlier_rmse", reg.inlier_rmse()},
            {"used", reg.used()},
            {"message", reg.message()}}},
          {"model_name", r.model_name()},
          {"model_version", r.model_version()},
          {"timing_ms",
           {{"queue", t.queue()},
            {"registration", t.registration()},
            {"encode", t.encode()},
            {"denoise", t.denoise()},
            {"total", t.total()}}},
          {"steps_run", r.steps_run()},
          {"batch_size", r.batch_size()}};
}

nlohmann::json StatusJson(const msg::ServerStatus& s) {
  const auto& c = s.counters();
  const auto& l = s.latency_ms();
  return {{"server_id", s.server_id()},
          {"ready", s.ready()},
          {"model_name", s.model_name()},
          {"model_version", s.model_version()},
          {"queue_depth", s.queue_depth()},
          {"in_flight", s.in_flight()},
          {"counters",
           {{"received", c.received()},
            {"ok", c.ok()},
            {"invalid_argument", c.invalid_argument()},
            {"overloaded", c.overloaded()},
            {"deadline_exceeded", c.deadline_exceeded()},
            {"model_unavailable", c.model_unavailable()},
            {"internal", c.internal()},
            {"dropped", c.dropped()},
            {"undelivered", c.undelivered()},
            {"malformed_samples", c.malformed_samples()},
            {"malformed_datagrams", c.malformed_datagrams()}}},
          {"latency_ms", {{"p50", l.p50()}, {"p90", l.p90()}, {"p95", l.p95()}, {"p99", l.p99()}}},
          {"stamp_ns", s.stamp_ns()},
          {"max_batch_size", s.max_batch_size()},
          {"max_queue_size", s.max_queue_size()},
          {"threads", s.threads()},
          {"draining", s.draining()}};
}

nlohmann::json InstancesJson(const std::vector<InstanceView>& instances) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& i : instances) {
    out.push_back({{"name", i.name},
                   {"alive", i.alive},
                   {"ready", i.ready},
                   {"matched", i.matched},
                   {"outstanding", i.outstanding},
                   {"status", StatusJson(i.status)}});
  }
  return out;
}

nlohmann::json ModelControlJson(const msg::ModelControlReply& r) {
  static const char* const kStates[] = {"AVAILABLE", "LOADING", "SERVING", "REFUSED"};
  nlohmann::json versions = nlohmann::json::array();
  for (const auto& v : r.versions()) {
    versions.push_back({{"model_name", v.model_name()},
                        {"version", v.version()},
                        {"state", kStates[std::min<unsigned>(static_cast<unsigned>(v.state()), 3)]},
                        {"message", v.message()}});
  }
  return {{"status", WireStatusName(r.status())},
          {"message", r.message()},
          {"model_name", r.model_name()},
          {"serving_version", r.serving_version()},
          {"versions", versions}};
}

}  // namespace adpro::client
