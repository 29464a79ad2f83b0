// What a participant received from the network and could not use: samples that did not
// deserialize (a boolean byte of 209, a sequence length past the payload, a truncated or
// oversized sample) and datagrams that the RTPS guard dropped before Fast DDS parsed them.
// Counted, logged at most once a second with the latest reason, never fatal.
// Thread-safe: Fast DDS's receive and listener threads count concurrently.
#pragma once
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace adpro::wire {

class MalformedInput {
 public:
  // `what` names the kind ("sample adpro::msg::DenoiseRequest", "datagram from 127.0.0.1:...").
  void CountSample(const std::string& what, const std::string& reason);
  void CountDatagram(const std::string& what, const std::string& reason);

  std::uint64_t samples() const { return samples_.load(std::memory_order_relaxed); }
  std::uint64_t datagrams() const { return datagrams_.load(std::memory_order_relaxed); }
  std::uint64_t total() const { return samples() + datagrams(); }

 private:
  void Log(const std::string& what, const std::string& reason);

  std::atomic<std::uint64_t> samples_{0};
  std::atomic<std::uint64_t> datagrams_{0};
  std::mutex log_mutex_;  // guards the rate limit below
  std::chrono::steady_clock::time_point last_log_{};
  std::uint64_t unlogged_ = 0;
};

}  // namespace adpro::wire
