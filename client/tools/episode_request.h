// Place-twin episodes as DenoiseRequests: the payloads of `adpro load` and of the simulated
// robot controller (the same clouds and embedding a real controller would send).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "adpro/msg/adpro.h"
#include "adpro/status.h"
#include "adpro/task/place_twin.h"

namespace adpro::client {

// What `--steps`, `--sampler`, `--no-inc` ... set on every request.
struct RequestSettings {
  unsigned steps = 0;  // 0 = the server's default
  std::string sampler = "ddpm";
  bool use_inc = true, use_og = true, use_sgc = true;
  std::string guidance = "default";  // default | paper | dsg
  std::uint64_t seed = 0;            // 0 = the server draws one
  unsigned deadline_ms = 0;
  std::string model_name;
  std::uint64_t model_version = 0;
};

Status ApplySettings(const RequestSettings& settings, msg::DenoiseRequest* request);

msg::DenoiseRequest RequestFromEpisode(const task::Episode& episode);

// `count` episodes of a split, `copies` twins each (1 or 2), from the split's first seed.
StatusOr<std::vector<task::Episode>> MakeEpisodes(task::Split split, int copies, std::size_t count,
                                                  std::uint64_t first_index = 0);

}  // namespace adpro::client
