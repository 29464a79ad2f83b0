#include "adpro/registration/feature_matching.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cassert>
#include <cstring>
#include <limits>
#include <random>
#include <thread>

#include "adpro/random.h"
#include "feature_screening.h"
#include "kept_scratch.h"
#include "matching_kernel.h"
#include "parallel_for.h"
#include "simd_clones.h"

namespace adpro {
namespace internal {
namespace {
std::atomic<bool> avx512_disabled{false};
}  // namespace
void DisableMatchingAvx512(bool disabled) { avx512_disabled.store(disabled); }
bool MatchingUsesAvx512() {
#if defined(ADPRO_GCC_X86_64)
  return !avx512_disabled.load() && __builtin_cpu_supports("avx512f");
#else
  return false;
#endif
}
}  // namespace internal

namespace {

// The indices of the points with a valid feature.
std::vector<std::uint32_t> ValidIndices(const CloudFeatures& f) {
  std::vector<std::uint32_t> index;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (f.valid[i]) index.push_back(static_cast<std::uint32_t>(i));
  }
  return index;
}

constexpr int kQueriesPerPass = 4;
// Rows of the dimension-major targets are padded to a multiple of the widest tile (two
// AVX-512 vectors).
constexpr int kTargetRowAlignment = 32;

// out_q[t] = ||targets[:, t] - query_q||^2 for kQueriesPerPass queries at once, targets
// stored dimension-major (row k holds coordinate k of every target, stride `stride`, a
// multiple of kTargetRowAlignment; the padding is computed and never read). Tiles of two
// vectors of targets x 4 queries keep their sums in registers across all dimensions: the
// earlier form, one pass over every target per dimension, spent its time streaming the four
// output rows through the cache (47 -> ~15 ms for 4096 x 4096 on 2 threads). The sum over
// dimensions runs in the same order as a plain loop, each term one subtract, multiply and
// add (the file is built with -ffp-contract=off, so no target fuses them): every variant
// gives the same bits. `Vector` is a GCC vector of floats; the body is inlined into each
// ISA's entry point below and compiled for it. No Eigen in here: Eigen code compiled for
// several SIMD widths in one binary would break the one-definition rule (FASTDDS.md,
// "Eigen, PCL and SIMD").
template <typename Vector>
__attribute__((always_inline)) inline void DistanceTiles(const float* targets, int dims, int stride,
                                                         const float* const* queries, float* const* out) {
  constexpr int kLanes = static_cast<int>(sizeof(Vector) / sizeof(float));
  static_assert(kQueriesPerPass == 4, "the tile below is written out for 4 queries");
  static_assert(kTargetRowAlignment % (2 * kLanes) == 0, "a tile must divide the padded rows");
  const float* __restrict q0 = queries[0];
  const float* __restrict q1 = queries[1];
  const float* __restrict q2 = queries[2];
  const float* __restrict q3 = queries[3];
  for (int t0 = 0; t0 < stride; t0 += 2 * kLanes) {
    Vector a0 = {}, b0 = {}, a1 = {}, b1 = {}, a2 = {}, b2 = {}, a3 = {}, b3 = {};
    const float* row = targets + t0;
    for (int k = 0; k < dims; ++k, row += stride) {
      Vector lo, hi;
      std::memcpy(&lo, row, sizeof lo);
      std::memcpy(&hi, row + kLanes, sizeof hi);
      Vector d;
      d = lo - q0[k]; a0 += d * d; d = hi - q0[k]; b0 += d * d;
      d = lo - q1[k]; a1 += d * d; d = hi - q1[k]; b1 += d * d;
      d = lo - q2[k]; a2 += d * d; d = hi - q2[k]; b2 += d * d;
      d = lo - q3[k]; a3 += d * d; d = hi - q3[k]; b3 += d * d;
    }
    std::memcpy(out[0] + t0, &a0, sizeof a0); std::memcpy(out[0] + t0 + kLanes, &b0, sizeof b0);
    std::memcpy(out[1] + t0, &a1, sizeof a1); std::memcpy(out[1] + t0 + kLanes, &b1, sizeof b1);
    std::memcpy(out[2] + t0, &a2, sizeof a2); std::memcpy(out[2] + t0 + kLanes, &b2, sizeof b2);
    std::memcpy(out[3] + t0, &a3, sizeof a3); std::memcpy(out[3] + t0 + kLanes, &b3, sizeof b3);
  }
}

// Eight floats as one value: the AVX2 clone keeps each in one register, the baseline clone
// in two SSE registers (GCC function multi-versioning picks the clone at load time).
typedef float Float32x8 __attribute__((vector_size(32)));

ADPRO_SIMD_CLONES __attribute__((optimize("O3")))
void SquaredDistances(const float* targets, int dims, int stride, const float* const* queries, float* const* out) {
  DistanceTiles<Float32x8>(targets, dims, stride, queries, out);
}

#if defined(ADPRO_GCC_X86_64)
// Sixteen floats per register on AVX-512: half the instructions of the AVX2 clone.
typedef float Float32x16 __attribute__((vector_size(64)));

__attribute__((target("avx512f"), optimize("O3")))
void SquaredDistancesAvx512(const float* targets, int dims, int stride, const float* const* queries,
                            float* const* out) {
  DistanceTiles<Float32x16>(targets, dims, stride, queries, out);
}
#endif

using SquaredDistancesKernel = void (*)(const float*, int, int, const float* const*, float* const*);

// The widest kernel this CPU (and OS) runs, unless a test asked for the portable one.
SquaredDistancesKernel ChosenKernel() {
#if defined(ADPRO_GCC_X86_64)
  if (internal::MatchingUsesAvx512()) return SquaredDistancesAvx512;
#endif
  return SquaredDistances;
}

// Dimension-major copy of the given feature columns, each row padded to whole tiles.
// Dimension-major copy of the given feature columns into `padded` (dims x stride floats),
// each row padded with zeros to whole tiles. Written a block of targets at a time: whole
// runs of each row instead of one float per row per target (4096 targets x 33 rows of
// strided writes missed the TLB on every one).
void FillPaddedTargets(const Eigen::MatrixXf& features, const std::vector<std::uint32_t>& columns, int stride,
                       float* padded) {
  constexpr std::size_t kBlock = 64;
  const std::size_t n = columns.size();
  const std::size_t ustride = static_cast<std::size_t>(stride);
  for (std::size_t t0 = 0; t0 < n; t0 += kBlock) {
    const std::size_t t1 = std::min(n, t0 + kBlock);
    for (int k = 0; k < kFpfhDimension; ++k) {
      float* row = padded + static_cast<std::size_t>(k) * ustride;
      for (std::size_t t = t0; t < t1; ++t) row[t] = features(k, columns[t]);
    }
  }
  for (int k = 0; k < kFpfhDimension; ++k) {
    std::fill(padded + static_cast<std::size_t>(k) * ustride + n, padded + static_cast<std::size_t>(k + 1) * ustride, 0.f);
  }
}

// The same in a vector of its own.
std::vector<float> PaddedTargets(const Eigen::MatrixXf& features, const std::vector<std::uint32_t>& columns,
                                 int stride) {
  std::vector<float> padded(static_cast<std::size_t>(kFpfhDimension) * static_cast<std::size_t>(stride));
  FillPaddedTargets(features, columns, stride, padded.data());
  return padded;
}

int PaddedStride(int count) { return (count + kTargetRowAlignment - 1) / kTargetRowAlignment * kTargetRowAlignment; }

// best[t] = min(best[t], d[t]), remembering `source` where d wins (strictly, so the lower
// source index keeps ties).
ADPRO_EXACT_SCAN_CLONES __attribute__((optimize("O3")))
void UpdateMinima(const float* __restrict d, int nt, int source, float* __restrict best, int* __restrict best_source) {
  for (int t = 0; t < nt; ++t) {
    const bool better = d[t] < best[t];
    best[t] = better ? d[t] : best[t];
    best_source[t] = better ? source : best_source[t];
  }
}

// argmin_t d[t], the first on ties. The values are finite squared distances, so the
// min reduction may be reordered (finite-math lets the compiler vectorize it).
ADPRO_EXACT_SCAN_CLONES __attribute__((optimize("O3", "finite-math-only", "no-signed-zeros")))
int ArgMin(const float* d, int nt) {
  float m = d[0];
  for (int t = 0; t < nt; ++t) m = d[t] < m ? d[t] : m;
  int arg = 0;
  while (d[arg] != m) ++arg;
  return arg;
}

}  // namespace

std::vector<float> internal::MatchingDistances(const Eigen::MatrixXf& targets, const Eigen::VectorXf& query) {
  assert(targets.rows() == kFpfhDimension && query.size() == kFpfhDimension);
  std::vector<std::uint32_t> columns(static_cast<std::size_t>(targets.cols()));
  for (std::size_t t = 0; t < columns.size(); ++t) columns[t] = static_cast<std::uint32_t>(t);
  const int stride = PaddedStride(static_cast<int>(columns.size()));
  const std::vector<float> padded = PaddedTargets(targets, columns, stride);
  std::vector<float> buffer(static_cast<std::size_t>(kQueriesPerPass) * static_cast<std::size_t>(stride));
  float* out[kQueriesPerPass];
  const float* queries[kQueriesPerPass];
  for (int q = 0; q < kQueriesPerPass; ++q) {
    out[q] = buffer.data() + static_cast<std::ptrdiff_t>(q) * stride;
    queries[q] = query.data();
  }
  ChosenKernel()(padded.data(), kFpfhDimension, stride, queries, out);
  return std::vector<float>(buffer.begin(), buffer.begin() + targets.cols());
}

namespace {

// The valid features of both clouds, numbered in order of their points (no copy: feature
// k of the source is column source_index[k] of its matrix).
struct CompactFeatures {
  const Eigen::MatrixXf* source_fpfh = nullptr;
  const Eigen::MatrixXf* target_fpfh = nullptr;
  std::vector<std::uint32_t> source_index, target_index;
  int sources() const { return static_cast<int>(source_index.size()); }
  int targets() const { return static_cast<int>(target_index.size()); }
  const float* source(int k) const { return source_fpfh->col(source_index[static_cast<std::size_t>(k)]).data(); }
  const float* target(int k) const { return target_fpfh->col(target_index[static_cast<std::size_t>(k)]).data(); }
};

// What both searches return: for each compact source its nearest compact target, and for
// each compact target its nearest compact source (-1 where a search did not need it).
std::vector<Correspondence> MutualPairs(const CompactFeatures& c, const std::vector<int>& target_of_source,
                                        const std::vector<int>& source_of_target) {
  std::vector<Correspondence> matches;
  for (std::size_t s = 0; s < target_of_source.size(); ++s) {
    const int r = target_of_source[s];
    if (r >= 0 && source_of_target[static_cast<std::size_t>(r)] == static_cast<int>(s)) {
      matches.push_back({c.source_index[s], c.target_index[static_cast<std::size_t>(r)]});
    }
  }
  return matches;
}

// Every pair's exact squared distance through the tiled kernel: the definition of the
// matches, and the search for features the screening cannot bound (non-finite or huge).
std::vector<Correspondence> ExhaustiveMutualMatches(const CompactFeatures& c, int threads) {
  const int ns = c.sources();
  const int nt = c.targets();
  const int dims = kFpfhDimension;
  const int stride = PaddedStride(nt);
  const std::vector<float> padded_targets = PaddedTargets(*c.target_fpfh, c.target_index, stride);
  // Each thread scans a contiguous range of sources and keeps its own per-target minima.
  const int workers_count =
      std::max(1, std::min(internal::ResolveThreadCount(threads), ns / kQueriesPerPass + 1));
  const std::size_t unt = static_cast<std::size_t>(nt);
  const SquaredDistancesKernel squared_distances = ChosenKernel();
  std::vector<std::vector<float>> thread_best(static_cast<std::size_t>(workers_count),
                                              std::vector<float>(unt, std::numeric_limits<float>::infinity()));
  std::vector<std::vector<int>> thread_best_source(static_cast<std::size_t>(workers_count), std::vector<int>(unt, -1));
  std::vector<int> target_of_source(static_cast<std::size_t>(ns), -1);
  const int chunk = (ns + workers_count - 1) / workers_count;
  auto work = [&](int worker) {
    const int begin = worker * chunk;
    const int end = std::min(ns, begin + chunk);
    std::vector<float> buffer(static_cast<std::size_t>(kQueriesPerPass) * static_cast<std::size_t>(stride));
    float* out[kQueriesPerPass];
    for (int q = 0; q < kQueriesPerPass; ++q) out[q] = buffer.data() + static_cast<std::ptrdiff_t>(q) * stride;
    float* best = thread_best[static_cast<std::size_t>(worker)].data();
    int* best_source = thread_best_source[static_cast<std::size_t>(worker)].data();
    for (int s = begin; s < end; s += kQueriesPerPass) {
      const int count = std::min(kQueriesPerPass, end - s);
      const float* queries[kQueriesPerPass];
      for (int q = 0; q < kQueriesPerPass; ++q) queries[q] = c.source(s + std::min(q, count - 1));
      squared_distances(padded_targets.data(), dims, stride, queries, out);
      for (int q = 0; q < count; ++q) {
        UpdateMinima(out[q], nt, s + q, best, best_source);
        target_of_source[static_cast<std::size_t>(s + q)] = ArgMin(out[q], nt);
      }
    }
  };
  // Each worker's range once, on the caller and the kept helpers (which thread runs a
  // range changes nothing: each writes its own slots).
  internal::ParallelFor(static_cast<std::size_t>(workers_count), workers_count, [&](std::size_t begin, std::size_t end) {
    for (std::size_t w = begin; w < end; ++w) work(static_cast<int>(w));
  }, /*block=*/1);
  // Merge the per-thread minima; workers scan increasing source ranges, so keeping the
  // earlier worker on ties matches one serial scan.
  std::vector<float> best = thread_best[0];
  std::vector<int> source_of_target = thread_best_source[0];
  for (int w = 1; w < workers_count; ++w) {
    for (std::size_t r = 0; r < unt; ++r) {
      if (thread_best[static_cast<std::size_t>(w)][r] < best[r]) {
        best[r] = thread_best[static_cast<std::size_t>(w)][r];
        source_of_target[r] = thread_best_source[static_cast<std::size_t>(w)][r];
      }
    }
  }
  return MutualPairs(c, target_of_source, source_of_target);
}

// The exact kernel's value for one pair, in its order: ascending dimensions, target minus
// query, one subtract, multiply and add each (this file is built with -ffp-contract=off).
float ExactSquaredDistance(const float* query, const float* target) {
  float sum = 0.f;
  for (int k = 0; k < kFpfhDimension; ++k) {
    const float d = target[k] - query[k];
    sum = sum + d * d;
  }
  return sum;
}

// Squared norms of the given columns, summed in double (their rounding is inside the bound).
std::vector<float> SquaredNorms(const Eigen::MatrixXf& features, const std::vector<std::uint32_t>& columns) {
  std::vector<float> norms(columns.size());
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const float* f = features.col(columns[i]).data();
    double sum = 0.0;
    for (Eigen::Index k = 0; k < features.rows(); ++k) sum += static_cast<double>(f[k]) * f[k];
    norms[i] = static_cast<float>(sum);
  }
  return norms;
}

// The screening's bound holds for finite features whose squared norms leave the sums far
// from overflow.
bool Screenable(const std::vector<float>& source_norms, const std::vector<float>& target_norms) {
  const auto bounded = [](const std::vector<float>& norms) {
    return std::all_of(norms.begin(), norms.end(), [](float v) { return std::isfinite(v) && v < 1e30f; });
  };
  return bounded(source_norms) && bounded(target_norms);
}

// The sources of one scan whose lower bound for one target came at or below that target's
// least upper bound so far, in scan order (their lower bounds beside them). A target that
// holds more than kColumnCandidates of them at once is resolved by an exact scan of its
// column instead.
constexpr std::size_t kColumnCandidates = 8;
// The screened search's arrays come from the calling thread's kept buffer up to this size
// (two 4096-point clouds at two workers need ~1.4 MB); larger calls allocate their own.
constexpr std::size_t kKeptMatchingBytes = std::size_t{4} << 20;
struct ColumnCandidate {
  int source;
  float lower;
};

struct ScanState {
  // Per target: the least upper bound so far; from nt on (the padded row) -inf, which no
  // lower bound reaches.
  float* limit = nullptr;
  ColumnCandidate* candidates = nullptr;  // kColumnCandidates slots per target
  std::uint8_t* count = nullptr;
  std::uint8_t* overflow = nullptr;

  static void Plan(std::size_t nt, std::size_t padded, internal::ScratchArena* arena) {
    arena->Add<float>(padded);
    arena->Add<ColumnCandidate>(nt * kColumnCandidates);
    arena->Add<std::uint8_t>(nt);
    arena->Add<std::uint8_t>(nt);
  }
  ScanState(std::size_t nt, std::size_t padded, internal::ScratchArena* arena)
      : limit(arena->Take<float>(padded)),
        candidates(arena->Take<ColumnCandidate>(nt * kColumnCandidates)),
        count(arena->Take<std::uint8_t>(nt)),
        overflow(arena->Take<std::uint8_t>(nt)) {
    std::fill(limit, limit + nt, std::numeric_limits<float>::infinity());
    std::fill(limit + nt, limit + padded, -std::numeric_limits<float>::infinity());
    std::fill(count, count + nt, std::uint8_t{0});
    std::fill(overflow, overflow + nt, std::uint8_t{0});
  }

  void Offer(std::size_t t, int source, float lower, float upper) {
    if (upper < limit[t]) limit[t] = upper;
    if (overflow[t]) return;
    ColumnCandidate* slots = candidates + t * kColumnCandidates;
    if (count[t] == kColumnCandidates) {
      std::size_t kept = 0;
      for (std::size_t k = 0; k < kColumnCandidates; ++k) {
        if (slots[k].lower <= limit[t]) slots[kept++] = slots[k];
      }
      count[t] = static_cast<std::uint8_t>(kept);
      if (kept == kColumnCandidates) {
        overflow[t] = 1;
        return;
      }
    }
    slots[count[t]++] = {source, lower};
  }
};

// The exhaustive search's matches from about half of its arithmetic. Every pair's distance
// is screened (feature_screening.h) into a lower and an upper bound of its exact value; a
// pair can be a row's or a column's exact minimum, or tie with it, only if its lower bound
// is at most the least upper bound in that row or column, and only those pairs are computed
// exactly. Ties go to the lower index, as in the exhaustive scan.
std::vector<Correspondence> ScreenedMutualMatches(const CompactFeatures& c, const std::vector<float>& source_norms,
                                                  const std::vector<float>& target_norms, int threads) {
  const int ns = c.sources();
  const int nt = c.targets();
  const std::size_t unt = static_cast<std::size_t>(nt);
  const int stride = PaddedStride(nt);
  const float relative_error = internal::ScreeningRelativeError(kFpfhDimension);
  const internal::ScreenKernels kernels = internal::ChosenScreenKernels(internal::MatchingUsesAvx512());
  constexpr int kNearBlock = internal::kNearBlock;
  constexpr int kQueries = internal::kScreenQueries;
  const int workers_count = std::max(1, std::min(internal::ResolveThreadCount(threads), ns / kQueries + 1));
  const int chunk = (ns + workers_count - 1) / workers_count;
  const std::size_t padded = static_cast<std::size_t>(stride);
  const std::size_t row_buffer = static_cast<std::size_t>(kQueries) * padded;
  // Every array of the call in one buffer that the calling thread keeps (~1.4 MB for 4096 x
  // 4096 at two workers): fresh, its ~350 pages were a third of the matching's time in a new
  // process.
  thread_local internal::KeptScratch<unsigned char> kept;
  internal::ScratchArena arena;
  arena.Add<float>(static_cast<std::size_t>(kFpfhDimension) * padded);
  arena.Add<float>(padded);
  for (int w = 0; w < workers_count; ++w) {
    ScanState::Plan(unt, padded, &arena);
    arena.Add<float>(row_buffer);
    arena.Add<int>(padded / kNearBlock);
  }
  arena.Allocate(&kept, kKeptMatchingBytes);
  float* const padded_targets = arena.Take<float>(static_cast<std::size_t>(kFpfhDimension) * padded);
  FillPaddedTargets(*c.target_fpfh, c.target_index, stride, padded_targets);
  // Padding targets screen as +inf (feature_screening.h).
  float* const padded_target_norms = arena.Take<float>(padded);
  std::copy(target_norms.begin(), target_norms.end(), padded_target_norms);
  std::fill(padded_target_norms + nt, padded_target_norms + padded, std::numeric_limits<float>::infinity());
  std::vector<ScanState> states;
  std::vector<float*> row_buffers;
  std::vector<int*> block_buffers;
  for (int w = 0; w < workers_count; ++w) {
    states.emplace_back(unt, padded, &arena);
    row_buffers.push_back(arena.Take<float>(row_buffer));
    block_buffers.push_back(arena.Take<int>(padded / kNearBlock));
  }
  std::vector<int> target_of_source(static_cast<std::size_t>(ns), -1);
  auto work = [&](int worker) {
    ScanState& state = states[static_cast<std::size_t>(worker)];
    const int begin = worker * chunk;
    const int end = std::min(ns, begin + chunk);
    float* const buffer = row_buffers[static_cast<std::size_t>(worker)];
    int* const blocks = block_buffers[static_cast<std::size_t>(worker)];
    float* out[kQueries];
    for (int q = 0; q < kQueries; ++q) out[q] = buffer + static_cast<std::ptrdiff_t>(q) * stride;
    for (int s0 = begin; s0 < end; s0 += kQueries) {
      const int count = std::min(kQueries, end - s0);
      const float* queries[kQueries];
      float query_norms[kQueries];
      float row_upper_minima[kQueries];
      for (int q = 0; q < kQueries; ++q) {
        const int s = s0 + std::min(q, count - 1);
        queries[q] = c.source(s);
        query_norms[q] = source_norms[static_cast<std::size_t>(s)];
      }
      kernels.screen_rows(padded_targets, padded_target_norms, kFpfhDimension, stride, queries,
                          query_norms, relative_error, out, row_upper_minima);
      for (int q = 0; q < count; ++q) {
        const int s = s0 + q;
        const float* lower = out[q];
        const float row_limit = row_upper_minima[q];
        const int near_blocks = kernels.near_blocks(lower, state.limit, row_limit, stride, blocks);
        float best = std::numeric_limits<float>::infinity();
        int best_target = -1;
        for (int b = 0; b < near_blocks; ++b) {
          const int t_end = std::min(nt, blocks[static_cast<std::size_t>(b)] + kNearBlock);
          for (int t = blocks[static_cast<std::size_t>(b)]; t < t_end; ++t) {
            const std::size_t ut = static_cast<std::size_t>(t);
            if (lower[t] <= row_limit) {
              const float d = ExactSquaredDistance(queries[q], c.target(t));
              if (d < best) {
                best = d;
                best_target = t;
              }
            }
            if (lower[t] <= state.limit[ut]) {
              const float upper = lower[t] + 2.f * relative_error * (query_norms[q] + target_norms[ut]);
              state.Offer(ut, s, lower[t], upper);
            }
          }
        }
        target_of_source[static_cast<std::size_t>(s)] = best_target;
      }
    }
  };
  // Each worker's range once, on the caller and the kept helpers (which thread runs a
  // range changes nothing: each writes its own slots).
  internal::ParallelFor(static_cast<std::size_t>(workers_count), workers_count, [&](std::size_t begin, std::size_t end) {
    for (std::size_t w = begin; w < end; ++w) work(static_cast<int>(w));
  }, /*block=*/1);

  // Each target that some source chose: its nearest source, exactly, among the candidates
  // that every scan kept (in increasing source order: scans cover increasing ranges).
  std::vector<int> source_of_target(unt, -1);
  std::vector<std::uint8_t> chosen(unt, 0);
  for (int t : target_of_source) {
    if (t >= 0) chosen[static_cast<std::size_t>(t)] = 1;
  }
  for (std::size_t t = 0; t < unt; ++t) {
    if (!chosen[t]) continue;
    float limit = std::numeric_limits<float>::infinity();
    bool overflow = false;
    for (const ScanState& state : states) {
      limit = std::min(limit, state.limit[t]);
      overflow = overflow || state.overflow[t] != 0;
    }
    const float* target_feature = c.target(static_cast<int>(t));
    float best = std::numeric_limits<float>::infinity();
    int best_source = -1;
    const auto consider = [&](int s) {
      const float d = ExactSquaredDistance(c.source(s), target_feature);
      if (d < best) {
        best = d;
        best_source = s;
      }
    };
    if (overflow) {
      for (int s = 0; s < ns; ++s) consider(s);
    } else {
      for (const ScanState& state : states) {
        const ColumnCandidate* slots = state.candidates + t * kColumnCandidates;
        for (std::size_t k = 0; k < state.count[t]; ++k) {
          if (slots[k].lower <= limit) consider(slots[k].source);
        }
      }
    }
    source_of_target[t] = best_source;
  }
  return MutualPairs(c, target_of_source, source_of_target);
}

CompactFeatures Compact(const CloudFeatures& source, const CloudFeatures& target) {
  CompactFeatures c;
  c.source_fpfh = &source.fpfh;
  c.target_fpfh = &target.fpfh;
  c.source_index = ValidIndices(source);
  c.target_index = ValidIndices(target);
  return c;
}

}  // namespace

std::vector<Correspondence> internal::ExhaustiveMutualFeatureMatches(const CloudFeatures& source,
                                                                     const CloudFeatures& target, int threads) {
  const CompactFeatures c = Compact(source, target);
  if (c.sources() == 0 || c.targets() == 0) return {};
  return ExhaustiveMutualMatches(c, threads);
}

std::vector<Correspondence> MutualFeatureMatches(const CloudFeatures& source,
                                                 const CloudFeatures& target, int threads) {
  const CompactFeatures c = Compact(source, target);
  if (c.sources() == 0 || c.targets() == 0) return {};
  const std::vector<float> source_norms = SquaredNorms(source.fpfh, c.source_index);
  const std::vector<float> target_norms = SquaredNorms(target.fpfh, c.target_index);
  if (!Screenable(source_norms, target_norms)) return ExhaustiveMutualMatches(c, threads);
  return ScreenedMutualMatches(c, source_norms, target_norms, threads);
}

std::vector<Correspondence> TupleTest(const std::vector<Correspondence>& matches,
                                      const PointCloud& source, const PointCloud& target,
                                      const TupleTestOptions& options) {
  std::vector<Correspondence> kept;
  const std::size_t n = matches.size();
  if (n == 0) return kept;
  std::mt19937_64 rng(options.seed);
  const UniformIndexSampler draw(n);
  // The matches' points side by side: the draws land anywhere in the list.
  std::vector<Eigen::Vector3f> source_points(n), target_points(n);
  for (std::size_t k = 0; k < n; ++k) {
    source_points[k] = source.points[matches[k].source];
    target_points[k] = target.points[matches[k].target];
  }
  const double tau = options.tuple_scale;
  const std::size_t trials = static_cast<std::size_t>(options.trials_per_match) * n;
  int accepted = 0;
  for (std::size_t trial = 0; trial < trials && accepted < options.maximum_tuple_count; ++trial) {
    const std::size_t c[3] = {draw(rng), draw(rng), draw(rng)};
    bool ok = true;
    for (int e = 0; e < 3 && ok; ++e) {
      const std::size_t a = c[e];
      const std::size_t b = c[(e + 1) % 3];
      const double ls = (source_points[a] - source_points[b]).norm();
      const double lt = (target_points[a] - target_points[b]).norm();
      ok = tau * ls < lt && lt < ls / tau;
    }
    if (!ok) continue;
    kept.insert(kept.end(), {matches[c[0]], matches[c[1]], matches[c[2]]});
    ++accepted;
  }
  return kept;
}

}  // namespace adpro
