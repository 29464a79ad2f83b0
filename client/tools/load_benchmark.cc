#include "load_benchmark.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <iomanip>
#include <mutex>
#include <ostream>
#include <random>
#include <thread>

#include <unistd.h>

#include "adpro/percentile.h"
#include "reply_json.h"

namespace adpro::client {
namespace {

using Clock = std::chrono::steady_clock;

struct Sample {
  CallCode code = CallCode::kOk;
  msg::StatusCode status = msg::STATUS_OK;
  double latency_ms = 0;
  float server[5] = {0, 0, 0, 0, 0};
  unsigned batch = 0;
  std::uint64_t version = 0;
  std::string instance;
  int attempts = 0;
  std::int64_t done_unix_ns = 0;
};


// Collects the outcomes of the requests sent inside the window.
class Recorder {
 public:
  void Sent() { ++sent_; }
  void Done(const CallResult& r) {
    Sample s;
    s.code = r.code;
    s.latency_ms = r.latency_ms;
    s.instance = r.instance;
    s.attempts = r.attempts;
    s.done_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
    if (r.code == CallCode::kOk) {
      s.status = r.reply.status();
      const auto& t = r.reply.timing_ms();
      s.server[0] = t.queue();
      s.server[1] = t.registration();
      s.server[2] = t.encode();
      s.server[3] = t.denoise();
      s.server[4] = t.total();
      s.batch = r.reply.batch_size();
      s.version = r.reply.model_version();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    samples_.push_back(s);
  }
  std::uint64_t sent() const { return sent_; }
  std::uint64_t done() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return samples_.size();
  }

  LevelResult Summarize(std::string mode, double load, double window_s) const {
    std::lock_guard<std::mutex> lock(mutex_);
    LevelResult out;
    out.mode = std::move(mode);
    out.load = load;
    out.window_s = window_s;
    out.sent = sent_;
    std::vector<double> latency, overhead, server[5];
    double batch_sum = 0;
    for (const Sample& s : samples_) {
      out.calls.push_back({s.done_unix_ns, s.latency_ms, s.code, s.instance, s.attempts, s.server[1]});
      if (s.code == CallCode::kTimeout) { ++out.timed_out; continue; }
      if (s.code == CallCode::kServerLost) { ++out.server_lost; continue; }
      if (s.code != CallCode::kOk) { ++out.not_sent; continue; }
      ++out.replied;
      if (s.attempts > 1) ++out.retried;
      ++out.by_status[std::min<unsigned>(static_cast<unsigned>(s.status), 5)];
      if (s.status != msg::STATUS_OK) continue;
      latency.push_back(s.latency_ms);
      overhead.push_back(s.latency_ms - s.server[4]);
      for (int i = 0; i < 5; ++i) server[i].push_back(s.server[i]);
      batch_sum += s.batch;
      ++out.ok_by_version[s.version];
      ++out.ok_by_instance[s.instance];
    }
    const double ok = static_cast<double>(out.by_status[msg::STATUS_OK]);
    out.throughput_rps = window_s > 0 ? ok / window_s : 0;
    const double qs[4] = {0.50, 0.90, 0.95, 0.99};
    for (int i = 0; i < 4; ++i) out.latency_ms[i] = Percentile(latency, qs[i]);
    for (int i = 0; i < 5; ++i) out.server_ms[i] = Percentile(server[i], 0.5);
    for (int i = 0; i < 4; ++i) out.registration_ms[i] = Percentile(server[1], qs[i]);
    out.overhead_p50_ms = Percentile(overhead, 0.5);
    out.mean_batch = ok > 0 ? batch_sum / ok : 0;
    return out;
  }

 private:
  std::atomic<std::uint64_t> sent_{0};
  mutable std::mutex mutex_;
  std::vector<Sample> samples_;
};

void Progress(const std::string& label, Clock::time_point start, double total_s, const Recorder& rec,
              const std::atomic<bool>& finished) {
  // A live line on a terminal; a line every 5 s in a log.
  const bool tty = isatty(fileno(stderr)) != 0;
  int tick = 0;
  while (!finished) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    if (!tty && ++tick % 10 != 0) continue;
    const double t = std::chrono::duration<double>(Clock::now() - start).count();
    std::fprintf(stderr, "%s[%s] %5.1f / %.0f s  sent %llu  answered %llu   %s", tty ? "\r" : "", label.c_str(),
                 std::min(t, total_s), total_s, static_cast<unsigned long long>(rec.sent()),
                 static_cast<unsigned long long>(rec.done()), tty ? "" : "\n");
  }
  if (tty) std::fprintf(stderr, "\n");
}

// Waits until every request counted as sent has an outcome (the client's own timeout
// guarantees one).
void AwaitOutcomes(const Recorder& rec, std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout + std::chrono::seconds(5);
  while (rec.done() < rec.sent() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

LevelResult RunClosed(Client& client, const std::vector<msg::DenoiseRequest>& payloads, int users,
                      const LoadOptions& o) {
  Recorder rec;
  const auto start = Clock::now();
  const auto window_start = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.warmup_s));
  const auto end = window_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.duration_s));
  std::atomic<bool> finished{false};
  std::thread progress;
  if (o.progress) {
    progress = std::thread(Progress, "closed c=" + std::to_string(users), start, o.warmup_s + o.duration_s,
                           std::cref(rec), std::cref(finished));
  }
  std::vector<std::thread> threads;
  for (int u = 0; u < users; ++u) {
    threads.emplace_back([&, u] {
      std::size_t next = static_cast<std::size_t>(u) * 7919;
      for (;;) {
        const auto now = Clock::now();
        if (now >= end) return;
        const bool counted = now >= window_start;
        if (counted) rec.Sent();
        CallResult r = client.Denoise(payloads[next++ % payloads.size()], CallOptions{o.timeout, o.retry_on_server_lost});
        if (counted) rec.Done(r);
      }
    });
  }
  for (auto& t : threads) t.join();
  finished = true;
  if (progress.joinable()) progress.join();
  return rec.Summarize("closed", users, o.duration_s);
}

LevelResult RunOpen(Client& client, const std::vector<msg::DenoiseRequest>& payloads, double rate,
                    const LoadOptions& o) {
  auto rec = std::make_shared<Recorder>();
  std::mt19937_64 rng(o.seed);
  std::exponential_distribution<double> gap(rate);
  const auto start = Clock::now();
  const auto window_start = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.warmup_s));
  const auto end = window_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.duration_s));
  std::atomic<bool> finished{false};
  std::thread progress;
  char label[64];
  std::snprintf(label, sizeof(label), "open %.1f/s", rate);
  if (o.progress) progress = std::thread(Progress, label, start, o.warmup_s + o.duration_s, std::cref(*rec), std::cref(finished));
  auto warm = std::make_shared<std::atomic<std::uint64_t>>(0);
  auto next = start;
  std::size_t index = 0;
  while (next < end) {
    std::this_thread::sleep_until(next);
    const bool counted = next >= window_start;
    if (counted) rec->Sent();
    else ++*warm;
    client.DenoiseAsync(payloads[index++ % payloads.size()], CallOptions{o.timeout, o.retry_on_server_lost},
                        [rec, warm, counted](CallResult r) {
      if (counted) rec->Done(r);
      else --*warm;
    });
    next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(gap(rng)));
  }
  AwaitOutcomes(*rec, o.timeout);
  while (*warm > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  finished = true;
  if (progress.joinable()) progress.join();
  return rec->Summarize("open", rate, o.duration_s);
}

}  // namespace

std::vector<LevelResult> RunLoad(Client& client, const std::vector<msg::DenoiseRequest>& payloads,
                                 const LoadOptions& options) {
  std::vector<LevelResult> out;
  for (int c : options.concurrency) out.push_back(RunClosed(client, payloads, c, options));
  for (double r : options.rates) out.push_back(RunOpen(client, payloads, r, options));
  return out;
}

nlohmann::json LoadResultsJson(const std::vector<LevelResult>& results) {
  nlohmann::json levels = nlohmann::json::array();
  for (const auto& r : results) {
    nlohmann::json status;
    for (unsigned i = 0; i < 6; ++i) status[WireStatusName(static_cast<msg::StatusCode>(i))] = r.by_status[i];
    levels.push_back({{"mode", r.mode},
                      {"load", r.load},
                      {"window_s", r.window_s},
                      {"sent", r.sent},
                      {"replied", r.replied},
                      {"timed_out", r.timed_out},
                      {"not_sent", r.not_sent},
                      {"server_lost", r.server_lost},
                      {"retried", r.retried},
                      {"accounted", r.sent == r.replied + r.timed_out + r.not_sent + r.server_lost},
                      {"by_status", status},
                      {"throughput_rps", r.throughput_rps},
                      {"latency_ms", {{"p50", r.latency_ms[0]}, {"p90", r.latency_ms[1]}, {"p95", r.latency_ms[2]},
                                      {"p99", r.latency_ms[3]}}},
                      {"server_ms_p50", {{"queue", r.server_ms[0]}, {"registration", r.server_ms[1]},
                                         {"encode", r.server_ms[2]}, {"denoise", r.server_ms[3]}, {"total", r.server_ms[4]}}},
                      {"server_registration_ms", {{"p50", r.registration_ms[0]}, {"p90", r.registration_ms[1]},
                                                  {"p95", r.registration_ms[2]}, {"p99", r.registration_ms[3]}}},
                      {"overhead_p50_ms", r.overhead_p50_ms},
                      {"mean_batch", r.mean_batch},
                      {"ok_by_instance", r.ok_by_instance},
                      {"ok_by_version", [&] {
                         nlohmann::json v = nlohmann::json::object();
                         for (const auto& [version, n] : r.ok_by_version) v[std::to_string(version)] = n;
                         return v;
                       }()}});
  }
  return levels;
}

void WriteCallsCsv(const std::vector<LevelResult>& results, std::ostream& out) {
  out << "mode,load,done_unix_ns,latency_ms,code,instance,attempts,registration_ms\n";
  for (const auto& r : results) {
    for (const auto& c : r.calls) {
      out << r.mode << "," << r.load << "," << c.done_unix_ns << "," << c.latency_ms << "," << CallCodeName(c.code) << ","
          << c.instance << "," << c.attempts << "," << c.registration_ms << "\n";
    }
  }
}

void WriteLoadCsv(const std::vector<LevelResult>& results, std::ostream& out) {
  out << "mode,load,window_s,sent,replied,timed_out,ok,invalid_argument,overloaded,deadline_exceeded,"
         "model_unavailable,internal,throughput_rps,p50_ms,p90_ms,p95_ms,p99_ms,server_queue_ms,"
         "server_registration_ms,server_encode_ms,server_denoise_ms,server_total_ms,overhead_p50_ms,mean_batch,"
         "registration_p90_ms,registration_p99_ms\n";
  for (const auto& r : results) {
    out << r.mode << "," << r.load << "," << r.window_s << "," << r.sent << "," << r.replied << "," << r.timed_out;
    for (auto n : r.by_status) out << "," << n;
    out << "," << r.throughput_rps;
    for (double v : r.latency_ms) out << "," << v;
    for (double v : r.server_ms) out << "," << v;
    out << "," << r.overhead_p50_ms << "," << r.mean_batch << "," << r.registration_ms[1] << "," << r.registration_ms[3]
        << "\n";
  }
}

void PrintLoadTable(const std::vector<LevelResult>& results, std::ostream& out) {
  out << "| mode | load | sent | replied | timed out | OK | OVERLOADED | DEADLINE | other | req/s | p50 ms | p90 ms | "
         "p95 ms | p99 ms | server total p50 | registration p50 / p99 | overhead p50 | mean batch |\n";
  out << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  out << std::fixed;
  for (const auto& r : results) {
    const auto other = r.by_status[msg::STATUS_INVALID_ARGUMENT] + r.by_status[msg::STATUS_MODEL_UNAVAILABLE] +
                       r.by_status[msg::STATUS_INTERNAL];
    out << "| " << r.mode << " | " << std::setprecision(r.mode == "open" ? 1 : 0) << r.load << " | " << r.sent << " | "
        << r.replied << " | " << r.timed_out << " | " << r.by_status[msg::STATUS_OK] << " | "
        << r.by_status[msg::STATUS_OVERLOADED] << " | " << r.by_status[msg::STATUS_DEADLINE_EXCEEDED] << " | " << other
        << " | " << std::setprecision(1) << r.throughput_rps << " | " << std::setprecision(2) << r.latency_ms[0] << " | "
        << r.latency_ms[1] << " | " << r.latency_ms[2] << " | " << r.latency_ms[3] << " | " << r.server_ms[4] << " | "
        << r.registration_ms[0] << " / " << r.registration_ms[3] << " | " << std::setprecision(3) << r.overhead_p50_ms << " | " << std::setprecision(1) << r.mean_batch << " |\n";
  }
}

}  // namespace adpro::client
