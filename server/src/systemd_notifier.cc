#include "systemd_notifier.h"

#include <systemd/sd-daemon.h>

#include <spdlog/spdlog.h>

namespace adpro::server {

SystemdNotifier::SystemdNotifier() {
  std::uint64_t usec = 0;
  // > 0 only when systemd set a watchdog for this very process (WATCHDOG_PID, if set, is ours).
  if (sd_watchdog_enabled(/*unset_environment=*/0, &usec) > 0) watchdog_usec_ = usec;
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

void SystemdNotifier::Watchdog() {
  if (!watchdog_enabled()) return;
  const std::int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::steady_clock::now().time_since_epoch())
                               .count();
  std::int64_t last = last_ping_ns_.load(std::memory_order_relaxed);
  // A quarter of the interval: the batcher beats at the interval, and a ping must not be
  // skipped because the last one was a hair less than one interval ago.
  const std::int64_t min_gap = static_cast<std::int64_t>(watchdog_usec_) * 1000 / 8;
  if (now - last < min_gap) return;
  if (!last_ping_ns_.compare_exchange_strong(last, now)) return;  // another thread pinged
  Notify("WATCHDOG=1");
}

}  // namespace adpro::server
