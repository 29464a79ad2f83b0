#include "adpro/serving/latency_window.h"

#include "adpro/percentile.h"

#include <algorithm>
#include <cmath>

namespace adpro {

LatencyWindow::LatencyWindow(std::size_t capacity) : capacity_(std::max<std::size_t>(capacity, 1)) {
  ring_.reserve(capacity_);
}

void LatencyWindow::Add(double latency_ms) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (ring_.size() < capacity_) {
    ring_.push_back(latency_ms);
  } else {
    ring_[next_] = latency_ms;
    next_ = (next_ + 1) % capacity_;
  }
}

LatencyPercentiles LatencyWindow::Percentiles() const {
  std::vector<double> copy;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    copy = ring_;
  }
  LatencyPercentiles out;
  out.count = copy.size();
  out.p50 = Percentile(copy, 0.50);
  out.p90 = Percentile(copy, 0.90);
  out.p95 = Percentile(copy, 0.95);
  out.p99 = Percentile(copy, 0.99);
  return out;
}

}  // namespace adpro
