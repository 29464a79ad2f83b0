// internal: the process's helper threads for ParallelFor, started once and kept.
//
// A registration at concurrency 1 splits its per-point passes over the engine's cores many
// times per request (every cloud's features, every outer iteration of a refinement, the
// encode's point MLP). A thread started for each such pass costs a clone, a fresh stack and
// fresh thread_local buffers (each of their pages a page fault on first touch), which ate
// most of what the second core gave: kept threads keep their buffers warm, and poll for a
// moment before they sleep, since the next pass usually follows within microseconds.
#pragma once

#include <cstddef>

namespace adpro::internal {

// Runs run() on the calling thread and on up to `helpers` of the kept helper threads that
// are idle now or become idle before the caller is done, and returns once every copy that
// started has returned. `run` must tolerate any number of copies, from one up (ParallelFor's
// blocks do: each copy takes the next block until none is left), and must not throw.
// Copies that no helper picked up by the time the caller's own returns never start, so the
// call never waits for a helper that is busy elsewhere.
void RunOnHelpers(std::size_t helpers, void (*run)(void*), void* context);

// The kept helper threads (the usable CPUs less one, at least one; started on first use).
std::size_t HelperThreadCount();

}  // namespace adpro::internal
