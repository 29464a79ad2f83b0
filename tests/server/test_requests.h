// Requests of the integration tests: place-twin validation episodes (made once per test
// process) as DenoiseRequests, fast settings (no registration, 10 steps) unless asked.
#pragma once
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "episode_request.h"

namespace adpro::testing {

inline const std::vector<task::Episode>& TestEpisodes() {
  static const std::vector<task::Episode> episodes = [] {
    auto made = client::MakeEpisodes(task::Split::kValidation, 1, 4);
    EXPECT_TRUE(made.ok()) << made.status().message();
    return made.ok() ? std::move(*made) : std::vector<task::Episode>();
  }();
  return episodes;
}

// A request for episode i % 4.
// steps 0: the server's default (with INC at most its M).
inline msg::DenoiseRequest TestRequest(std::size_t i, std::uint64_t seed, bool inc = false, unsigned steps = 0) {
  const auto& episodes = TestEpisodes();
  msg::DenoiseRequest r = client::RequestFromEpisode(episodes[i % episodes.size()]);
  client::RequestSettings s;
  s.use_inc = inc;
  s.steps = steps;
  s.seed = seed;
  EXPECT_TRUE(client::ApplySettings(s, &r).ok());
  return r;
}

}  // namespace adpro::testing
