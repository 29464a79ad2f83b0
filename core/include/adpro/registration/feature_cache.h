// A bounded LRU cache of CloudFeatures. A robot's gripper model repeats in every request,
// so its subsampling, normals and FPFH are computed once and reused.
//
// Key: a 64-bit hash of the raw cloud's bytes plus its size and every option that shapes
// the features (point count, voxel size, seed, feature options). Two different clouds
// colliding on the hash is astronomically unlikely (2^-64 per pair) and documented, not
// checked. Thread-safe: every method may be called from any thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>

#include "adpro/registration/features.h"

namespace adpro {

struct FeatureCacheOptions {
  std::size_t max_entries = 16;
  std::size_t max_bytes = std::size_t{64} << 20;  // 64 MiB of features
};

struct FeatureCacheStats {
  std::uint64_t hits = 0;
  std::uint64_t misses = 0;
  std::uint64_t evictions = 0;
  std::size_t entries = 0;
  std::size_t bytes = 0;
};

class FeatureCache {
 public:
  explicit FeatureCache(FeatureCacheOptions options = {});

  // The cached features for `key`, or nullptr (counted as a miss).
  std::shared_ptr<const CloudFeatures> Find(std::uint64_t key);
  // Inserts (or replaces) and evicts least-recently-used entries beyond the bounds. An
  // entry larger than max_bytes on its own is not cached.
  void Insert(std::uint64_t key, std::shared_ptr<const CloudFeatures> features);
  FeatureCacheStats Stats() const;
  void Clear();

 private:
  struct Entry {
    std::uint64_t key;
    std::shared_ptr<const CloudFeatures> features;
    std::size_t bytes;
  };
  void EvictLocked();

  const FeatureCacheOptions options_;
  mutable std::mutex mutex_;  // guards everything below
  std::list<Entry> lru_;      // front = most recently used
  std::unordered_map<std::uint64_t, std::list<Entry>::iterator> index_;
  FeatureCacheStats stats_;
};

}  // namespace adpro
