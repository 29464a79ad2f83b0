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
  std::uint32_t threads = 1;     // its capacity hint
};

// The index of the chosen instance, or -1 when none is eligible (or all are excluded). Two
// eligible instances other than `exclude` are drawn at random; the one with fewer of this
// client's outstanding calls per core wins, a tie at random. One instance: that one.
// The queue depth an instance reports is not used: it is a status period old (0.2-1 s), and
// every client reads the same one, so all of them would leave the instance that last
// reported a queue for the same one that did not, together (measured with 16 clients on three instances: 89 / 83 /
// 20 calls, and OVERLOADED replies from the two that took the herd; docs/fleet.md).
// A client's own count is exact, and the clients' independent draws spread the rest.
int ChooseInstance(const std::vector<InstanceLoad>& instances, const std::string& exclude, std::mt19937_64* rng);

}  // namespace adpro::client
