#!/usr/bin/env bash
# Benchmark B4 (../shared/BENCHMARKS.md): adpro-server under load, measured with `adpro load`.
# In one run, on one machine, with the same payloads (place-twin test episodes):
#   1. the server as configured (continuous batching, max batch 32): closed loop over
#      concurrency levels;
#   2. the same server with max batch 1 (how openpi's and LeRobot's policy servers work);
#   3. the DDS floor: the same payloads against a server that does no work (--echo-only);
#   4. open loop at about 2x the capacity measured in 1, for 60 s: every request must be
#      answered OK, OVERLOADED or DEADLINE_EXCEEDED, and the server must stay up.
# Writes docs/benchmarks/server/{batched,batch1,floor,overload}.{json,csv} and b4.md.
#   bash bench/server_b4.sh [--quick]        (after building the release preset)
# The request settings are B4_REQUEST (default: DDPM, 100 steps, no INC, no OG: the
# network-bound baseline policy, where batching matters; see docs/server.md).
set -euo pipefail
cd "$(dirname "$0")/.."

build="${ADPRO_BUILD:-build/release}"
out="${B4_OUT:-docs/benchmarks/server}"
domain="${ADPRO_DOMAIN:-61}"
request="${B4_REQUEST:---steps 100 --no-inc --no-og}"
levels="1,2,4,8,16,32,64"
warmup=3
duration=10
overload_s=60
if [[ "${1:-}" == "--quick" ]]; then levels="1,32"; warmup=1; duration=3; overload_s=10; fi
profiles=(--profiles deploy/fastdds/same_host.xml --profile adpro_same_host)
mkdir -p "$out"

# shellcheck source=bench/server_common.sh
source bench/server_common.sh
start_server_named() {  # name, flags...
  local name=$1
  shift
  "$build/server/adpro-server" --config deploy/server.yaml --domain "$domain" --service adpro_b4 "$@" \
    >"$out/server_$name.log" 2>&1 &
  server=$!
  ensure_server_started "$out/server_$name.log"
}
load() {  # name, warm-up s, window s, adpro load flags...
  local name=$1 warm=$2 window=$3
  shift 3
  # shellcheck disable=SC2086
  "$build/client/adpro" load --domain "$domain" --service adpro_b4 "${profiles[@]}" --wait-ms 60000 \
    --timeout-ms 30000 --warmup "$warm" --duration "$window" $request \
    --json "$out/$name.json" --csv "$out/$name.csv" "$@" | tee "$out/$name.md"
}

echo "== batched (max batch 32)"
start_server_named batched
load batched "$warmup" "$duration" --concurrency "$levels"
stop_server

echo "== max batch 1"
start_server_named batch1 --max-batch-size 1
load batch1 "$warmup" "$duration" --concurrency "$levels"
stop_server

echo "== DDS floor (no work)"
start_server_named floor --echo-only
load floor "$warmup" "$duration" --concurrency "1,32"
stop_server

capacity=$(grep -o '"throughput_rps": [0-9.]*' "$out/batched.json" | awk '{ if ($2 > m) m = $2 } END { print m }')
rate=$(awk -v c="$capacity" 'BEGIN { printf "%.1f", 2 * c }')
echo "== open loop at 2x capacity ($rate requests/s, capacity $capacity) for $overload_s s"
start_server_named overload
load overload 2 "$overload_s" --rate "$rate"
alive="no"
if kill -0 "$server" 2>/dev/null; then alive="yes"; fi
stop_server

{
  echo "# B4 results ($(date -u +%Y-%m-%d), $(nproc) cores, request: $request)"
  echo
  echo "## Batched (max batch 32)"; echo; cat "$out/batched.md"; echo
  echo "## Max batch 1"; echo; cat "$out/batch1.md"; echo
  echo "## DDS floor (server does no work)"; echo; cat "$out/floor.md"; echo
  echo "## Open loop at 2x capacity ($rate requests/s) for $overload_s s; server still up afterwards: $alive"; echo
  cat "$out/overload.md"
} >"$out/b4.md"
echo "wrote $out/b4.md"
