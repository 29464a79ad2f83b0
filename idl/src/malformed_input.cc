#include "adpro/wire/malformed_input.h"

#include <spdlog/spdlog.h>

namespace adpro::wire {

void MalformedInput::CountSample(const std::string& what, const std::string& reason) {
  samples_.fetch_add(1, std::memory_order_relaxed);
  Log(what, reason);
}

void MalformedInput::CountDatagram(const std::string& what, const std::string& reason) {
  datagrams_.fetch_add(1, std::memory_order_relaxed);
  Log(what, reason);
}

void MalformedInput::Log(const std::string& what, const std::string& reason) {
  // A peer can send malformed input as fast as the network allows: one line a second at most.
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(log_mutex_);
  if (last_log_ != std::chrono::steady_clock::time_point{} && now - last_log_ < std::chrono::seconds(1)) {
    ++unlogged_;
    return;
  }
  if (unlogged_ > 0) {
    spdlog::warn("malformed {} dropped: {} (and {} more since the last report; {} samples, {} datagrams in all)", what,
                 reason, unlogged_, samples(), datagrams());
  } else {
    spdlog::warn("malformed {} dropped: {} ({} samples, {} datagrams in all)", what, reason, samples(), datagrams());
  }
  unlogged_ = 0;
  last_log_ = now;
}

}  // namespace adpro::wire
