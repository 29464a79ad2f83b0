#!/usr/bin/env bash
# Soak (issue #14): adpro-server with its shipped configuration (deploy/server.yaml, the
# default policy (ADP-3: INC, OG, SGC), same-host profile) for SOAK_MINUTES (20) at half its capacity,
# with a mix of
#   valid requests     `adpro load`, open loop (Poisson) at half the capacity measured first,
#                      one 60 s window per minute, so p99 comes per minute;
#   invalid requests   a second `adpro load` at 2 requests/s whose requests ask for 5000
#                      steps (INVALID_ARGUMENT, options.num_steps);
#   clients that go    every 20 s a third `adpro load` with 2 calls in flight that is killed
#                      after 3 s (SIGKILL and SIGINT alternately): its work is cancelled or
#                      answered to a reader that is gone.
# Every 10 s the server's RSS, thread count and open file descriptors are sampled.
# Writes docs/benchmarks/soak/{samples.csv, valid.json, invalid.json, summary.md}.
#   bash bench/soak.sh            (after building the release preset)
#   SOAK_MINUTES=2 bash bench/soak.sh   (a short check of the script itself)
set -euo pipefail
cd "$(dirname "$0")/.."

build="${ADPRO_BUILD:-build/release}"
out="${SOAK_OUT:-docs/benchmarks/soak}"
minutes="${SOAK_MINUTES:-20}"
domain="${ADPRO_DOMAIN:-63}"
service=adpro_soak
profiles=(--profiles deploy/fastdds/same_host.xml --profile adpro_same_host)
adpro=("$build/client/adpro")
mkdir -p "$out"

"$build/server/adpro-server" --config deploy/server.yaml --domain "$domain" --service "$service" \
  >"$out/server.log" 2>&1 &
server=$!
children=()
cleanup() {
  for pid in "${children[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  if kill -0 "$server" 2>/dev/null; then kill -TERM "$server"; wait "$server" || true; fi
}
trap cleanup EXIT

# As B6: more distinct payloads than the feature cache holds, and the capacity at the
# concurrency where the batcher is full. 16 payloads at concurrency 4 measured a capacity
# (46.5 requests/s) that the server could not sustain for 20 minutes at half of it.
episodes="${SOAK_EPISODES:-64}"
common=(--domain "$domain" --service "$service" "${profiles[@]}" --wait-ms 60000 --timeout-ms 10000 --no-progress
  --episodes "$episodes")

echo "== capacity: closed loop, concurrency 16, 20 s"
"${adpro[@]}" load "${common[@]}" --concurrency 16 --warmup 3 --duration 20 --json "$out/capacity.json" >/dev/null
capacity=$(/usr/bin/python3 -c "import json;print(json.load(open('$out/capacity.json'))['levels'][0]['throughput_rps'])")
rate=$(/usr/bin/python3 -c "print(round($capacity / 2, 2))")
echo "capacity $capacity req/s -> soak at $rate req/s for $minutes min"

sample() {  # elapsed_s
  local rss parts threads fds faults
  rss=$(awk '/^VmRSS/ {print $2}' "/proc/$server/status")
  # RSS = private (heap, stacks) + file-backed (code pages of the libraries, read in as
  # paths first run) + shared memory (Fast DDS's segments, touched as their rings wrap).
  parts=$(awk '/^RssAnon/ {a=$2} /^RssFile/ {f=$2} /^RssShmem/ {s=$2} END {print a "," f "," s}' "/proc/$server/status")
  threads=$(awk '/Threads/ {print $2}' "/proc/$server/status")
  fds=$(ls "/proc/$server/fd" | wc -l)
  faults=$(awk '{print $10}' "/proc/$server/stat")  # minor page faults so far
  echo "$1,$rss,$parts,$threads,$fds,$faults" >>"$out/samples.csv"
}
echo "elapsed_s,rss_kib,rss_anon_kib,rss_file_kib,rss_shmem_kib,threads,fds,minor_faults" >"$out/samples.csv"

rates=$(/usr/bin/python3 -c "print(','.join(['$rate'] * $minutes))")
"${adpro[@]}" load "${common[@]}" --rate "$rates" --warmup 0 --duration 60 --json "$out/valid.json" \
  >"$out/valid.md" 2>&1 &
valid=$!
children+=("$valid")
"${adpro[@]}" load "${common[@]}" --rate 2 --warmup 0 --duration $((minutes * 60 - 10)) --steps 5000 --seed 7 \
  --json "$out/invalid.json" >"$out/invalid.md" 2>&1 &
invalid=$!
children+=("$invalid")

start=$(date +%s)
kills=0
next_leaver=20
next_reference=30
echo "elapsed_s,features_p50_ms" >"$out/reference.csv"
while kill -0 "$valid" 2>/dev/null; do
  now=$(($(date +%s) - start))
  sample "$now"
  if ((now >= next_reference)); then
    # The machine's own speed beside the server (this VM drifts by 20-30% an hour): INC's
    # feature stage on 8 validation episodes, one thread, in a separate process.
    "$build/tools/adpro-bench-inc" --episodes 8 --copies 1 --threads 1 --json "$out/reference.json" >/dev/null 2>&1 &&
      /usr/bin/python3 -c "import json;print('$now,' + str(json.load(open('$out/reference.json'))['summary']['features']['p50_ms']))" \
        >>"$out/reference.csv" || true
    next_reference=$((next_reference + 60))
  fi
  if ((now >= next_leaver)); then
    # In the background, so that a slow exit never delays the samples.
    signal=KILL
    if ((kills % 2 == 1)); then signal=INT; fi
    (
      "${adpro[@]}" load "${common[@]}" --concurrency 2 --warmup 0 --duration 30 >/dev/null 2>&1 &
      leaver=$!
      sleep 3
      kill -"$signal" "$leaver" 2>/dev/null || true
      wait "$leaver" 2>/dev/null || true
    ) &
    kills=$((kills + 1))
    next_leaver=$((next_leaver + 20))
  fi
  sleep 10
done
wait "$valid" || true
wait "$invalid" || true
sample $(($(date +%s) - start))
"${adpro[@]}" status --domain "$domain" --service "$service" "${profiles[@]}" --wait-ms 30000 >"$out/status.json" || true
# Did the server itself slow down, or the machine? The same closed loop (concurrency 1,
# 15 s) on the soaked server once its backlog is gone, then on a fresh one started right after.
for _ in $(seq 60); do
  "${adpro[@]}" status --domain "$domain" --service "$service" "${profiles[@]}" --wait-ms 5000 >"$out/idle.json" 2>/dev/null || true
  if /usr/bin/python3 -c "import json,sys;s=json.load(open('$out/idle.json'));sys.exit(0 if s['queue_depth']==0 and s['in_flight']==0 else 1)" 2>/dev/null; then break; fi
  sleep 1
done
"${adpro[@]}" load "${common[@]}" --concurrency 1 --warmup 2 --duration 15 --json "$out/probe_soaked.json" >/dev/null
kill -TERM "$server"
wait "$server" || true
"$build/server/adpro-server" --config deploy/server.yaml --domain "$domain" --service "$service" \
  >"$out/server_fresh.log" 2>&1 &
server=$!
"${adpro[@]}" load "${common[@]}" --concurrency 1 --warmup 2 --duration 15 --json "$out/probe_fresh.json" >/dev/null
kill -TERM "$server"
wait "$server" || true
fastdds shm clean >/dev/null 2>&1 || true  # what the killed clients left in /dev/shm

/usr/bin/python3 - "$out" "$capacity" "$rate" "$minutes" "$kills" "$build" <<'PY'
import csv, json, statistics, sys
out, capacity, rate, minutes, kills, build = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
samples = list(csv.DictReader(open(f"{out}/samples.csv")))
def col(k): return [int(r[k]) for r in samples]
t, rss, threads, fds = [int(r["elapsed_s"]) for r in samples], col("rss_kib"), col("threads"), col("fds")
def after_first_minute(k):
    return [int(r[k]) for tt, r in zip(t, samples) if tt >= 60]
after_first = after_first_minute("rss_kib")
rss_1min = after_first[0] if after_first else rss[0]
growth = (max(after_first) / rss_1min - 1) * 100 if after_first else 0.0
def part_growth(k):  # MiB at the first sample at >= 60 s, and the largest after it
    v = after_first_minute(k)
    return f"{v[0]/1024:.1f} -> {max(v)/1024:.1f}" if v else "-"
valid = json.load(open(f"{out}/valid.json"))
levels = valid["levels"]
p99 = [lv["latency_ms"]["p99"] for lv in levels]
sent = sum(lv["sent"] for lv in levels)
timed_out = sum(lv["timed_out"] for lv in levels)
try:
    status = json.load(open(f"{out}/status.json"))["counters"]
except Exception:
    status = {}
ok = lambda b: "met" if b else "NOT met"
def slope(v):  # ms per minute, least squares
    return statistics.linear_regression(range(len(v)), v).slope if len(v) >= 2 else 0.0
lines = [
    f"# Soak: {minutes} min at {rate:g} req/s (half of the measured {capacity:.1f} req/s)",
    "",
    f"Command: `ADPRO_BUILD={build} SOAK_MINUTES={minutes} bash bench/soak.sh` (deploy/server.yaml: the served policy, ADP-3 with INC, OG, SGC; same-host profile).",
    f"Mix: valid requests (open loop), 2 req/s invalid (num_steps 5000), {kills} clients killed mid-run (SIGKILL / SIGINT alternately, 2 calls in flight each).",
    "",
    "| check | target | measured | |",
    "|---|---|---|---|",
    f"| RSS growth after the first minute | <= 5% | {growth:+.1f}% ({rss_1min/1024:.1f} -> max {max(after_first or rss)/1024:.1f} MiB) | {ok(growth <= 5)} |",
    f"| of which private / file-backed / shared memory (MiB) | | {part_growth('rss_anon_kib')} / {part_growth('rss_file_kib')} / {part_growth('rss_shmem_kib')} | |",
    f"| threads | flat | {min(threads)}..{max(threads)} | {ok(max(threads) - min(threads) <= 2)} |",
    f"| open file descriptors | flat | {min(fds)}..{max(fds)} | {ok(max(fds) - min(fds) <= 4)} |",
    f"| p99 of the last minute / first minute | <= 1.2x | {p99[-1]:.1f} / {p99[0]:.1f} ms = {p99[-1]/p99[0]:.2f}x | {ok(p99[-1] <= 1.2 * p99[0])} |",
    f"| valid calls timed out | 0 | {timed_out} of {sent} | {ok(timed_out == 0)} |",
    "",
    "p99 per minute (ms): " + ", ".join(f"{v:.1f}" for v in p99),
    # One minute's p99 is about its 8th-worst call; a steady server's varies by ~15% from
    # minute to minute on this VM, so the trend is read beside the check above.
    f"Median of the per-minute p99s, first 5 minutes {statistics.median(p99[:5]):.1f} ms, last 5 {statistics.median(p99[-5:]):.1f} ms; "
    f"least-squares trend {slope(p99):+.1f} ms per minute.",
    "",
    "Server counters at the end: " + ", ".join(f"{k} {v}" for k, v in status.items()),
]
probe = {}
for name in ("soaked", "fresh"):
    lv = json.load(open(f"{out}/probe_{name}.json"))["levels"][0]
    probe[name] = (lv["server_registration_ms"]["p50"], lv["server_ms_p50"]["total"], lv["latency_ms"]["p50"])
lines += ["", "End probe, closed loop at concurrency 1 for 15 s: the soaked server registration p50 "
          f"{probe['soaked'][0]:.1f} ms, server total p50 {probe['soaked'][1]:.1f} ms; a fresh server right after "
          f"{probe['fresh'][0]:.1f} / {probe['fresh'][1]:.1f} ms.",
          "Machine reference (INC's features on 8 validation episodes, one thread, p50 ms, once a minute): "
          + ", ".join(r["features_p50_ms"][:5] for r in csv.DictReader(open(f"{out}/reference.csv"))),
          f"Minor page faults of the server: {samples[-1]['minor_faults']} in {t[-1]} s "
          f"({(int(samples[-1]['minor_faults']) - int(samples[1]['minor_faults'])) / max(1, t[-1] - t[1]):.0f}/s after the first sample)."]
open(f"{out}/summary.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
