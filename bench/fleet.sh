#!/usr/bin/env bash
# Fleet benchmark (docs/fleet.md), release build, same host (deploy/fastdds/same_host.xml):
#  1. capacity: one instance pinned to core 0 vs two instances pinned to cores 0 and 1
#     (taskset, one engine thread each), `adpro load` closed loop at concurrency 8 with the
#     default policy, the load generator unpinned; its CPU time is reported;
#  2. failover: two instances and a closed loop at concurrency 4 without retry; 20 times
#     kill -9 one instance (alternating), then restart it; per kill, the time from the kill to
#     the last call it ended with kServerLost; and the calls lost (timed out) in all of it;
#  3. reply traffic: 1, 8 and 32 client processes on one instance, each at concurrency 1:
#     replies each client received against its own.
#   bash bench/fleet.sh [build/release] [out_dir]
set -euo pipefail
build=${1:-build/release}
out=${2:-docs/benchmarks/fleet}
mkdir -p "$out"
domain=${ADPRO_BENCH_DOMAIN:-77}
service=adpro_fleet_bench
servers=()
stop_all() {
  for p in "${servers[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${servers[@]}"; do wait "$p" 2>/dev/null || true; done
  servers=()
}
trap stop_all EXIT

start_instance() {  # name core -> pid in $started
  local name=$1 core=$2
  taskset -c "$core" "$build/server/adpro-server" --config deploy/server.yaml --domain "$domain" --service "$service" \
    --instance "$name" --threads 1 >"$out/server_$name.log" 2>&1 &
  started=$!
  servers+=("$started")
}
load() {  # json extra...
  local json=$1
  shift
  "$build/client/adpro" load --domain "$domain" --service "$service" --no-progress --wait-ms 60000 --json "$json" "$@"
}

# 1. Capacity.
capacity() {  # label instances...
  local label=$1
  shift
  local core=0
  for name in "$@"; do
    start_instance "$name" "$core"
    core=$((core + 1))
  done
  # bash's time: user, system and wall seconds of the load generator.
  local TIMEFORMAT="%U %S %R"
  { time "$build/client/adpro" load --domain "$domain" --service "$service" --no-progress --wait-ms 60000 \
    --min-instances "$#" --concurrency 8 --warmup 3 --duration 30 --json "$out/capacity_${label}.json" \
    >"$out/capacity_${label}.txt"; } 2>"$out/capacity_${label}.time"
  stop_all
}
capacity one alpha
capacity two alpha beta

# 2. Failover: 20 kills.
start_instance alpha 0
alpha=$started
start_instance beta 1
beta=$started
kills="$out/kills.csv"
echo "instance,kill_unix_ns" >"$kills"
load "$out/failover.json" --min-instances 2 --concurrency 4 --warmup 2 --duration 150 \
  --calls-csv "$out/failover_calls.csv" >"$out/failover.txt" &
loader=$!
sleep 8
for i in $(seq 1 20); do
  if ((i % 2)); then name=beta pid=$beta core=1; else name=alpha pid=$alpha core=0; fi
  echo "$name,$(date +%s%N)" >>"$kills"
  kill -KILL "$pid"
  wait "$pid" 2>/dev/null || true
  sleep 2
  start_instance "$name" "$core"
  if [[ "$name" == beta ]]; then beta=$started; else alpha=$started; fi
  sleep 4  # model load, warm-up, matching
done
wait "$loader"
stop_all

# 3. Reply traffic: N clients on one instance.
start_instance alpha 0
for n in 1 8 32; do
  pids=()
  for c in $(seq 1 "$n"); do
    load "$out/replies_${n}_$c.json" --concurrency 1 --warmup 2 --duration 10 --no-inc --no-og >/dev/null &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p"; done
done
stop_all

/usr/bin/python3 - "$out" <<'EOF'
import csv, json, statistics, sys, glob
out = sys.argv[1]
lines = ["# Fleet benchmark (bench/fleet.sh)", ""]
cap = {}
for label in ("one", "two"):
    j = json.load(open(f"{out}/capacity_{label}.json"))
    lvl = j["levels"][0]
    user, sys_, wall = (float(x) for x in open(f"{out}/capacity_{label}.time").read().split()[-3:])
    cap[label] = lvl["throughput_rps"]
    lines.append(f"capacity {label}: {lvl['throughput_rps']:.2f} req/s, p50 {lvl['latency_ms']['p50']:.1f} ms, "
                 f"ok by instance {lvl['ok_by_instance']}, load generator CPU {100 * (user + sys_) / wall:.0f}% of one core")
lines.append(f"ratio two / one: {cap['two'] / cap['one']:.2f}")
kills = list(csv.DictReader(open(f"{out}/kills.csv")))
calls = list(csv.DictReader(open(f"{out}/failover_calls.csv")))
fo = []
for k in kills:
    t = int(k["kill_unix_ns"])
    ended = [int(c["done_unix_ns"]) for c in calls if c["code"] == "server_lost" and c["instance"] == k["instance"]
             and t <= int(c["done_unix_ns"]) <= t + 10_000_000_000]
    fo.append((max(ended) - t) / 1e9 if ended else None)
measured = sorted(x for x in fo if x is not None)
lvl = json.load(open(f"{out}/failover.json"))["levels"][0]
lines.append(f"failover: {len(measured)} of {len(fo)} kills ended pending calls; kill -> last kServerLost "
             f"p50 {statistics.median(measured):.2f} s, max {measured[-1]:.2f} s, "
             f"p99 {measured[min(len(measured) - 1, int(0.99 * len(measured)))]:.2f} s; every value: "
             + ", ".join(f"{x:.2f}" for x in measured))
lines.append(f"failover run: sent {lvl['sent']}, OK {lvl['by_status']['OK']}, server_lost {lvl['server_lost']}, "
             f"timed out {lvl['timed_out']}, not sent {lvl['not_sent']}, other statuses "
             f"{ {k: v for k, v in lvl['by_status'].items() if k != 'OK' and v} }")
for n in (1, 8, 32):
    rows = [json.load(open(p)) for p in glob.glob(f"{out}/replies_{n}_*.json")]
    received = [r["client_replies"]["received"] for r in rows]
    own = [r["client_replies"]["received"] - r["client_replies"]["for_other_clients"] for r in rows]
    ok = sum(r["levels"][0]["by_status"]["OK"] for r in rows)
    ratio = statistics.median(a / max(1, b) for a, b in zip(received, own))
    lines.append(f"reply traffic, {n} clients: each received a median {ratio:.1f} replies per reply of its own "
                 f"({sum(received)} received in all for {sum(own)} own; {ok} OK in the windows)")
open(f"{out}/results.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
