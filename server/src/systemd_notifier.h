// What adpro-server tells systemd when it runs as a Type=notify service (sd_notify(3),
// deploy/systemd/adpro-server.service): READY=1 once the model is checked and warmed up,
// STOPPING=1 when the drain begins, a one-line STATUS for `systemctl status`, and WATCHDOG=1
// while the engine is alive. Outside systemd ($NOTIFY_SOCKET unset) it does nothing.
//
// The watchdog: the engine's batcher calls Alive() from its loop (the heartbeat, which stops
// when a step hangs or a registration runs past its limit); a thread of this class sends
// WATCHDOG=1 every quarter of WatchdogSec while the last Alive() is less than half of it
// old. sd_notify is a blocking sendmsg, so the batcher itself never calls it.
#pragma once
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

namespace adpro::server {

class SystemdNotifier {
 public:
  // Reads $NOTIFY_SOCKET and the watchdog's $WATCHDOG_USEC / $WATCHDOG_PID; with a watchdog,
  // starts the thread that pings.
  SystemdNotifier();
  ~SystemdNotifier();
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  void Ready(const std::string& status);
  void Stopping(const std::string& status);
  void Status(const std::string& status);
  // The engine is alive now. Thread-safe, never blocks.
  void Alive();

  bool watchdog_enabled() const { return watchdog_.count() > 0; }
  // How often the engine should call Alive(): an eighth of WatchdogSec (at least 1 ms).
  std::chrono::microseconds alive_period() const;

 private:
  void Notify(const std::string& state);
  void PingLoop();

  std::chrono::microseconds watchdog_{0};  // WatchdogSec; 0: no watchdog for this process
  std::atomic<std::int64_t> alive_ns_{0};  // steady clock of the last Alive()
  std::mutex mutex_;                       // guards stop_
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread pinger_;
};

}  // namespace adpro::server
