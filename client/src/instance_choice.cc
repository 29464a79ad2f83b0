#include "instance_choice.h"

#include <algorithm>

namespace adpro::client {

int ChooseInstance(const std::vector<InstanceLoad>& instances, const std::string& exclude, std::mt19937_64* rng) {
  std::vector<int> eligible;
  for (std::size_t i = 0; i < instances.size(); ++i) {
    if (instances[i].eligible && instances[i].name != exclude) eligible.push_back(static_cast<int>(i));
  }
  if (eligible.empty()) return -1;
  if (eligible.size() == 1) return eligible[0];
  std::uniform_int_distribution<std::size_t> pick(0, eligible.size() - 1);
  const std::size_t a = pick(*rng);
  std::size_t b = pick(*rng);
  while (b == a) b = pick(*rng);
  // This client's outstanding calls per core; cross-multiplied to stay in integers.
  const auto work = [&](int i) { return instances[i].outstanding; };
  const auto cores = [&](int i) { return static_cast<std::size_t>(std::max<std::uint32_t>(1, instances[i].threads)); };
  const int x = eligible[a], y = eligible[b];
  const std::size_t wx = work(x) * cores(y), wy = work(y) * cores(x);
  if (wx != wy) return wx < wy ? x : y;
  return std::uniform_int_distribution<int>(0, 1)(*rng) == 0 ? x : y;
}

}  // namespace adpro::client
