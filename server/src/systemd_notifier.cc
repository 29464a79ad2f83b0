#include "systemd_notifier.h"

#include <pthread.h>
#include <systemd/sd-daemon.h>

#include <algorithm>

#include <spdlog/spdlog.h>

namespace adpro::server {
namespace {

std::int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SystemdNotifier::SystemdNotifier() {
  std::uint64_t usec = 0;
  // > 0 only when systemd set a watchdog for this very process (WATCHDOG_PID, if set, is ours).
  if (sd_watchdog_enabled(/*unset_environment=*/0, &usec) > 0 && usec > 0) {
    watchdog_ = std::chrono::microseconds(usec);
    pinger_ = std::thread([this] {
      pthread_setname_np(pthread_self(), "adpro-watchdog");
      PingLoop();
    });
  }
}

SystemdNotifier::~SystemdNotifier() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (pinger_.joinable()) pinger_.join();
}

std::chrono::microseconds SystemdNotifier::alive_period() const {
  return std::max(std::chrono::microseconds(1000), watchdog_ / 8);
}

void SystemdNotifier::Notify(const std::string& state) {
  // < 0: the socket is there but the datagram failed; 0: not run by a service manager.
  if (const int rc = sd_notify(/*unset_environment=*/0, state.c_str()); rc < 0) {
    spdlog::warn("systemd: sd_notify failed ({}): {}", rc, state);
  }
}

void SystemdNotifier::Ready(const std::string& status) { Notify("READY=1\nSTATUS=" + status); }

void SystemdNotifier::Stopping(const std::string& status) { Notify("STOPPING=1\nSTATUS=" + status); }

void SystemdNotifier::Status(const std::string& status) { Notify("STATUS=" + status); }

void SystemdNotifier::Alive() { alive_ns_.store(SteadyNs(), std::memory_order_relaxed); }

void SystemdNotifier::PingLoop() {
  const auto tick = std::max(std::chrono::microseconds(1000), watchdog_ / 4);
  const std::int64_t fresh_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(watchdog_ / 2).count();
  bool silent = false;  // said once that the engine stopped beating
  std::unique_lock<std::mutex> lock(mutex_);
  while (!cv_.wait_for(lock, tick, [&] { return stop_; })) {
    const std::int64_t alive = alive_ns_.load(std::memory_order_relaxed);
    if (alive == 0) continue;  // no engine yet: systemd watches only once READY=1 was sent
    const std::int64_t age = SteadyNs() - alive;
    if (age <= fresh_ns) {
      Notify("WATCHDOG=1");
      silent = false;
    } else if (!silent) {
      spdlog::error("systemd: the engine has not beaten for {} ms: no watchdog ping (systemd restarts the service)",
                    age / 1'000'000);
      silent = true;
    }
  }
}

}  // namespace adpro::server
