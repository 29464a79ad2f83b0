// What adpro-server tells systemd when it runs as a Type=notify service (sd_notify(3),
// deploy/systemd/adpro-server.service): READY=1 once the model is checked and warmed up,
// STOPPING=1 when the drain begins, WATCHDOG=1 while the engine's batcher loop turns, and a
// one-line STATUS for `systemctl status`. Outside systemd ($NOTIFY_SOCKET unset) it does
// nothing.
#pragma once
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

namespace adpro::server {

class SystemdNotifier {
 public:
  // Reads $NOTIFY_SOCKET and the watchdog's $WATCHDOG_USEC / $WATCHDOG_PID.
  SystemdNotifier();

  void Ready(const std::string& status);
  void Stopping(const std::string& status);
  void Status(const std::string& status);
  // WATCHDOG=1, at most once per watchdog_interval(); thread-safe and cheap otherwise, so the
  // batcher's heartbeat may call it every time.
  void Watchdog();

  bool watchdog_enabled() const { return watchdog_usec_ > 0; }
  // How often a live server pings: half of WatchdogSec, so that one late ping is no restart.
  std::chrono::microseconds watchdog_interval() const { return std::chrono::microseconds(watchdog_usec_ / 2); }

 private:
  void Notify(const std::string& state);

  std::uint64_t watchdog_usec_ = 0;  // 0: no watchdog for this process
  std::atomic<std::int64_t> last_ping_ns_{0};
};

}  // namespace adpro::server
