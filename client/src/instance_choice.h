// Which instance of a fleet gets the next call: the power of two choices (Mitzenmacher) over
// the instances that may take one, by outstanding work. No DDS here, so that the choice is
// tested on its own.
#pragma once
#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace adpro::client {

struct InstanceLoad {
  std::string name;
  bool eligible = false;         // alive, ready, and its request writer and reply reader matched
  std::size_t outstanding = 0;   // this client's calls on it, exact
  std::uint32_t reported = 0;    // queue depth + in flight of its last status (all clients, stale)
  std::uint32_t threads = 1;     // its capacity hint
};

// The index of the chosen instance, or -1 when none is eligible (or all are excluded). Two
// eligible instances other than `exclude` are drawn at random; the one with less work per
// core wins, where the work is this client's outstanding calls plus what the instance last
// reported. One instance: that one.
int ChooseInstance(const std::vector<InstanceLoad>& instances, const std::string& exclude, std::mt19937_64* rng);

}  // namespace adpro::client
