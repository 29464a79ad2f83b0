// How many CPUs this process may run on: its affinity mask (taskset, cgroup cpusets), not
// the machine's count, so that an engine pinned to one core sizes itself for one core.
#pragma once

namespace adpro {

// At least 1. Falls back to std::thread::hardware_concurrency where there is no mask.
int UsableCpuCount();

}  // namespace adpro
