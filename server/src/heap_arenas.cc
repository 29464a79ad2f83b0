#include "heap_arenas.h"

#include <malloc.h>

#include <spdlog/spdlog.h>

#include "adpro/usable_cpus.h"

namespace adpro::server {

int LimitHeapArenas(int configured, int engine_threads) {
#ifdef __GLIBC__
  if (configured < 0) return 0;
  const int arenas = configured > 0 ? configured : (engine_threads > 0 ? engine_threads : UsableCpuCount());
  if (mallopt(M_ARENA_MAX, arenas) != 1) {
    spdlog::warn("heap_arenas: glibc refused M_ARENA_MAX = {}", arenas);
    return 0;
  }
  spdlog::debug("heap arenas: at most {}", arenas);
  return arenas;
#else
  (void)configured;
  (void)engine_threads;
  return 0;
#endif
}

}  // namespace adpro::server
