#include "adpro/registration/feature_cache.h"

namespace adpro {

FeatureCache::FeatureCache(FeatureCacheOptions options) : options_(options) {}

std::shared_ptr<const CloudFeatures> FeatureCache::Find(std::uint64_t key) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = index_.find(key);
  if (it == index_.end()) {
    ++stats_.misses;
    return nullptr;
  }
  lru_.splice(lru_.begin(), lru_, it->second);
  ++stats_.hits;
  return it->second->features;
}

void FeatureCache::Insert(std::uint64_t key, std::shared_ptr<const CloudFeatures> features) {
  if (!features) return;
  const std::size_t bytes = features->MemoryBytes();
  if (bytes > options_.max_bytes || options_.max_entries == 0) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (const auto it = index_.find(key); it != index_.end()) {
    stats_.bytes -= it->second->bytes;
    lru_.erase(it->second);
    index_.erase(it);
  }
  lru_.push_front(Entry{key, std::move(features), bytes});
  index_[key] = lru_.begin();
  stats_.bytes += bytes;
  EvictLocked();
}

void FeatureCache::EvictLocked() {
  while (!lru_.empty() && (lru_.size() > options_.max_entries || stats_.bytes > options_.max_bytes)) {
    stats_.bytes -= lru_.back().bytes;
    index_.erase(lru_.back().key);
    lru_.pop_back();
    ++stats_.evictions;
  }
  stats_.entries = lru_.size();
}

FeatureCacheStats FeatureCache::Stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  FeatureCacheStats s = stats_;
  s.entries = lru_.size();
  return s;
}

void FeatureCache::Clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  lru_.clear();
  index_.clear();
  stats_.bytes = 0;
  stats_.entries = 0;
}

}  // namespace adpro
