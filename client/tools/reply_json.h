// Wire messages as JSON, for `adpro denoise`, `adpro status` and the load tool's output.
#pragma once
#include <nlohmann/json.hpp>

#include <vector>

#include "adpro/client/client.h"
#include "adpro/geometry/pose.h"
#include "adpro/msg/adpro.h"

namespace adpro::client {

const char* WireStatusName(msg::StatusCode code);  // "OK", "INVALID_ARGUMENT", ...
nlohmann::json PoseJson(const msg::Pose& pose);
nlohmann::json PoseJson(const Pose& pose);  // the same fields, from core's pose
nlohmann::json ReplyJson(const msg::DenoiseReply& reply);
nlohmann::json StatusJson(const msg::ServerStatus& status);
// The fleet as a client sees it (`adpro instances`).
nlohmann::json InstancesJson(const std::vector<InstanceView>& instances);
nlohmann::json ModelControlJson(const msg::ModelControlReply& reply);

}  // namespace adpro::client
