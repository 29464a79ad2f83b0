#!/usr/bin/env bash
# Benchmark B6 (issue 15): ADP's promise in server terms, in one run on one machine.
#   1. INC registration per request at concurrency 1 (the reply's timing_ms.registration,
#      p50 and p99), the server's default policy (ADP-3 since 2026-12-24, ADP-10 before: INC + OG + SGC);
#   2. capacity at concurrency 16 and 32: the default ADP policy against the same server
#      running DDPM-100 without INC and OG (the vanilla policy ADP claims to beat);
#   3. scaling: the ADP server pinned to 1 core against 2 cores (taskset; the engine
#      sizes itself from its affinity mask), with the CPU the load generator took.
# Payloads: --episodes distinct place-twin test episodes (default 64: more clouds than the
# server's feature cache holds, so no request reuses another's features, as for a robot
# whose scene and held object change every time).
# Writes docs/benchmarks/server/b6.md and the JSON of every level beside it.
#   bash bench/server_b6.sh [--quick]        (after building the release preset)
# B6_CONFIG names another server YAML (an A/B of one policy setting on the same binary). Its
# relative paths (the model repository) are relative to its folder: keep the copy in deploy/.
set -euo pipefail
cd "$(dirname "$0")/.."

build="${ADPRO_BUILD:-build/release}"
out="${B6_OUT:-docs/benchmarks/server}"
domain="${ADPRO_DOMAIN:-62}"
episodes="${B6_EPISODES:-64}"
config="${B6_CONFIG:-deploy/server.yaml}"
c1_s=60
window=10
warmup=3
if [[ "${1:-}" == "--quick" ]]; then c1_s=5; window=3; warmup=1; fi
profiles=(--profiles deploy/fastdds/same_host.xml --profile adpro_same_host)
ddpm=(--steps 100 --no-inc --no-og)
mkdir -p "$out"

# shellcheck source=bench/server_common.sh
source bench/server_common.sh
start_server() {  # name, cpu list, flags...
  local name=$1 cpus=$2
  shift 2
  taskset -c "$cpus" "$build/server/adpro-server" --config "$config" --domain "$domain" --service adpro_b6 \
    "$@" >"$out/b6_server_$name.log" 2>&1 &
  server=$!
  server_log="$out/b6_server_$name.log"
  ensure_server_started "$server_log"
}
cpu_s() {  # user + system CPU seconds of a process so far
  awk '{ printf "%.2f", ($14 + $15) / 100 }' "/proc/$1/stat"
}
machine_busy_s() {  # CPU seconds the whole machine was busy so far (all but idle and iowait)
  awk '/^cpu / { printf "%.2f", ($2 + $3 + $4 + $7 + $8) / 100 }' /proc/stat
}
load() {  # name, concurrency list, window s, adpro load flags...
  local name=$1 levels=$2 win=$3
  shift 3
  local before_server before_machine
  before_server=$(cpu_s "$server")
  before_machine=$(machine_busy_s)
  if ! "$build/client/adpro" load --domain "$domain" \
    --service adpro_b6 "${profiles[@]}" --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes "$episodes" \
    --warmup "$warmup" --duration "$win" --concurrency "$levels" --json "$out/b6_$name.json" "$@" \
    >"$out/b6_$name.md"; then
    kill -0 "$server" 2>/dev/null || echo "b6: the server ($config) is not running" >&2
    echo "b6: adpro load failed; $server_log ends:" >&2
    tail -n 3 "$server_log" >&2 || true
    exit 1
  fi
  # The machine's busy time less the server's: the load generator (and whatever else ran).
  echo "$before_server $(cpu_s "$server") $before_machine $(machine_busy_s)" >"$out/b6_$name.cpu"
  cat "$out/b6_$name.md"
}

echo "== 1. registration at concurrency 1, ${c1_s} s (the default ADP, 2 cores)"
start_server adp_2cores 0,1
load c1 1 "$c1_s"
echo "== 2. the default ADP at 16 and 32"
load adp_2cores 16,32 "$window"
echo "== 2. DDPM-100 without INC and OG at 16 and 32"
load ddpm_2cores 16,32 "$window" "${ddpm[@]}"
stop_server
echo "== 3. the default ADP on 1 core"
start_server adp_1core 0
load adp_1core 16,32 "$window"
stop_server

python_summary() {
  /usr/bin/python3 - "$out" "$window" <<'EOF'
import json, sys
out, window = sys.argv[1], float(sys.argv[2])
def levels(name):
    return {int(l["load"]): l for l in json.load(open(f"{out}/b6_{name}.json"))["levels"]}
def cpu(name, who):
    s0, s1, m0, m1 = map(float, open(f"{out}/b6_{name}.cpu").read().split())
    return s1 - s0 if who == "server" else (m1 - m0) - (s1 - s0)
c1 = levels("c1")[1]
reg = c1["server_registration_ms"]
print(f"INC registration at concurrency 1: p50 {reg['p50']:.1f} ms, p99 {reg['p99']:.1f} ms "
      f"(target <= 8 / <= 20); client p50 {c1['latency_ms']['p50']:.1f} ms, {c1['throughput_rps']:.1f} req/s\n")
adp, ddpm, one = levels("adp_2cores"), levels("ddpm_2cores"), levels("adp_1core")
print("| concurrency | ADP req/s (2 cores) | DDPM-100 req/s (2 cores) | ADP / DDPM | ADP req/s (1 core) | 2 cores / 1 core |")
print("|---|---|---|---|---|---|")
for c in sorted(adp):
    a, d, o = adp[c]["throughput_rps"], ddpm[c]["throughput_rps"], one[c]["throughput_rps"]
    print(f"| {c} | {a:.1f} | {d:.1f} | {a / d:.2f} | {o:.1f} | {a / o:.2f} |")
print()
for name in ("c1", "adp_2cores", "ddpm_2cores", "adp_1core"):
    n = len(levels(name))
    print(f"- {name}: server CPU {cpu(name, 'server'):.1f} s, load generator (machine less server) CPU "
          f"{cpu(name, 'client'):.1f} s over {n} level(s), each a warm-up plus its window")
EOF
}
{
  echo "# B6 results ($(date -u +%Y-%m-%d), $(nproc) cores, $episodes distinct payloads)"
  echo
  python_summary
  echo
  for name in c1 adp_2cores ddpm_2cores adp_1core; do
    echo "## $name"; echo; cat "$out/b6_$name.md"; echo
  done
} >"$out/b6.md"
cat "$out/b6.md"
