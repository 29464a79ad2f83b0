// `adpro load`: benchmark B4 (../shared/BENCHMARKS.md). Closed loop (N users, each sending
// its next request when the last one is answered) over concurrency levels, and open loop
// (Poisson arrivals at a set rate). Each level has a warm-up and a fixed measuring window;
// only requests sent inside the window count, and every one of them is accounted for: a
// reply (by status) or a client-side timeout, so sent == replied + timed out.
#pragma once
#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "adpro/client/client.h"

namespace adpro::client {

struct LoadOptions {
  std::vector<int> concurrency;      // closed-loop levels
  std::vector<double> rates;         // open-loop arrival rates, requests per second
  double warmup_s = 2.0;
  double duration_s = 10.0;          // the measuring window of each level
  std::chrono::milliseconds timeout{30'000};  // per call
  bool progress = true;              // a live line on stderr
  std::uint64_t seed = 1;            // Poisson arrivals and payload choice
  bool retry_on_server_lost = false; // CallOptions::retry_on_server_lost for every call
};

// One call of a level's window, for what the aggregates hide (bench/fleet.sh: the time from
// a kill to the last call it ended).
struct CallRecord {
  std::int64_t done_unix_ns = 0;     // when its outcome arrived (system clock)
  double latency_ms = 0;
  CallCode code = CallCode::kOk;
  std::string instance;
  int attempts = 0;
  double registration_ms = 0;        // the reply's timing_ms.registration (0 without a reply)
};

struct LevelResult {
  std::string mode;                  // "closed" or "open"
  double load = 0;                   // concurrency, or rate in requests per second
  double window_s = 0;
  std::uint64_t sent = 0, replied = 0, timed_out = 0, not_sent = 0;
  std::uint64_t server_lost = 0;     // of not_sent+...: ended with kServerLost (counted apart)
  std::uint64_t retried = 0;         // replies that came from a second instance (retry_on_server_lost)
  std::uint64_t by_status[6] = {0, 0, 0, 0, 0, 0};  // indexed by msg::StatusCode
  double throughput_rps = 0;         // OK replies per second of window
  double latency_ms[4] = {0, 0, 0, 0};  // p50 p90 p95 p99, client side, OK replies
  double server_ms[5] = {0, 0, 0, 0, 0};  // medians of the reply's queue, registration, encode, denoise, total
  double registration_ms[4] = {0, 0, 0, 0};  // p50 p90 p95 p99 of the reply's timing_ms.registration
  double overhead_p50_ms = 0;        // median of (client latency - server total)
  double mean_batch = 0;
  std::map<std::uint64_t, std::uint64_t> ok_by_version;  // OK replies per model version
  std::map<std::string, std::uint64_t> ok_by_instance;   // OK replies per server instance
  std::vector<CallRecord> calls;
};

std::vector<LevelResult> RunLoad(Client& client, const std::vector<msg::DenoiseRequest>& payloads,
                                 const LoadOptions& options);

nlohmann::json LoadResultsJson(const std::vector<LevelResult>& results);
void WriteLoadCsv(const std::vector<LevelResult>& results, std::ostream& out);
// One row per call of every level: mode, load, done_unix_ns, latency_ms, code, instance, attempts.
void WriteCallsCsv(const std::vector<LevelResult>& results, std::ostream& out);
void PrintLoadTable(const std::vector<LevelResult>& results, std::ostream& out);

}  // namespace adpro::client
