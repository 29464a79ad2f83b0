// Latency percentiles over the most recent replies (a bounded ring), for the status topic.
#pragma once
#include <cstddef>
#include <mutex>
#include <vector>

namespace adpro {

struct LatencyPercentiles {
  double p50 = 0, p90 = 0, p95 = 0, p99 = 0;
  std::size_t count = 0;  // samples they were computed from
};

class LatencyWindow {
 public:
  explicit LatencyWindow(std::size_t capacity = 2048);
  void Add(double latency_ms);
  LatencyPercentiles Percentiles() const;

 private:
  const std::size_t capacity_;
  mutable std::mutex mutex_;  // guards below
  std::vector<double> ring_;
  std::size_t next_ = 0;
};

}  // namespace adpro
