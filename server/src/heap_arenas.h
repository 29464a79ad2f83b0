// How many heap arenas glibc's malloc may create (mallopt M_ARENA_MAX).
//
// glibc gives each thread that allocates an arena of its own, up to 8 per core. A request's
// large buffers (clouds, features, search trees) are freed into the arena of the thread that
// ran it, and every arena keeps its own high-water mark of freed memory, so with ~20 threads
// a server's RSS rises for minutes under steady load before it levels off. Fewer arenas hold
// less of it (docs/reliability.md, "Soak"; off by default, server.yaml's heap_arenas).
#pragma once

namespace adpro::server {

// Call before the process starts its threads: arenas already made stay. `configured`: 0 =
// one per engine core (`engine_threads`, or the usable CPUs when that is 0), -1 = leave
// glibc's default, N > 0 = N. Returns the limit set (0 where none was, or without glibc).
int LimitHeapArenas(int configured, int engine_threads);

}  // namespace adpro::server
