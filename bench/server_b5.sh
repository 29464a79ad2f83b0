#!/usr/bin/env bash
# Benchmark B5 (../shared/BENCHMARKS.md): hot swap under load. In one run:
#   1. capacity: closed loop at concurrency 32 for a few seconds;
#   2. baseline: open loop at half that rate for 60 s, no swaps;
#   3. the same open loop for 60 s while a new version is written into the repository
#      (written as .<v>.tmp, then renamed) and swapped in every ~2.5 s, alternately by
#      SIGHUP and by `adpro models load`, plus one broken (truncated) version offered.
# Targets: 0 failed requests, replies from every swapped-in version, p99 during the swaps
# <= 2x the baseline's p99. Writes docs/benchmarks/server/b5.{md,json} and the raw runs.
#   bash bench/server_b5.sh [--quick]        (after building the release preset)
set -euo pipefail
cd "$(dirname "$0")/.."

build="${ADPRO_BUILD:-build/release}"
out="${B5_OUT:-docs/benchmarks/server}"
domain="${ADPRO_DOMAIN:-63}"
request="${B5_REQUEST:---steps 100 --no-inc --no-og}"
window=60
swaps=22
if [[ "${1:-}" == "--quick" ]]; then window=15; swaps=5; fi
profiles=(--profiles deploy/fastdds/same_host.xml --profile adpro_same_host)
conn=(--domain "$domain" --service adpro_b5 "${profiles[@]}")
mkdir -p "$out"
repo="$(mktemp -d -t adpro-b5-repo.XXXXXX)"
mkdir -p "$repo/adp-reference"
cp -r models/adp-reference/1 "$repo/adp-reference/1"

# shellcheck source=bench/server_common.sh
source bench/server_common.sh
cleanup() { stop_server; rm -rf "$repo"; }
trap cleanup EXIT
start_server() {  # log name
  "$build/server/adpro-server" --config deploy/server.yaml --domain "$domain" --service adpro_b5 \
    --model-repository "$repo" >"$out/server_b5_$1.log" 2>&1 &
  server=$!
  ensure_server_started "$out/server_b5_$1.log"
}
new_version() {  # version [broken]
  local v=$1
  cp -r models/adp-reference/1 "$repo/adp-reference/.$v.tmp"
  if [[ "${2:-}" == "broken" ]]; then
    truncate -s -1000 "$repo/adp-reference/.$v.tmp/model.safetensors"
  fi
  mv "$repo/adp-reference/.$v.tmp" "$repo/adp-reference/$v"
}
# shellcheck disable=SC2086
run_load() {  # name, load flags...
  local name=$1
  shift
  "$build/client/adpro" load "${conn[@]}" --wait-ms 60000 --timeout-ms 30000 --no-progress $request \
    --json "$out/$name.json" "$@"
}

start_server capacity
run_load b5_capacity --concurrency 32 --warmup 2 --duration 5 >/dev/null
capacity=$(grep -o '"throughput_rps": [0-9.]*' "$out/b5_capacity.json" | awk '{print $2}')
rate=$(awk -v c="$capacity" 'BEGIN { printf "%.1f", c / 2 }')
echo "capacity $capacity requests/s: load at $rate requests/s for $window s"

echo "== baseline (no swaps)"
run_load b5_baseline --rate "$rate" --warmup 2 --duration "$window" | tee "$out/b5_baseline.md"
stop_server

echo "== with $swaps swaps and one broken version"
start_server swaps
run_load b5_swaps --rate "$rate" --warmup 2 --duration "$window" >"$out/b5_swaps.md" &
load_pid=$!
sleep 3
gap=$(awk -v w="$window" -v n="$swaps" 'BEGIN { printf "%.2f", (w - 4) / (n + 1) }')
broken_reply=""
for ((i = 0; i < swaps; i++)); do
  v=$((i + 2))
  new_version "$v"
  if ((i % 2 == 0)); then
    kill -HUP "$server"
  else
    "$build/client/adpro" models load adp-reference "$v" "${conn[@]}" >/dev/null || true
  fi
  if ((i == swaps / 2)); then
    new_version 999 broken
    broken_reply=$("$build/client/adpro" models load adp-reference 999 "${conn[@]}" | tr -d '\n' | head -c 600 || true)
    rm -rf "$repo/adp-reference/999"
  fi
  sleep "$gap"
done
wait "$load_pid"
cat "$out/b5_swaps.md"
stop_server

swapped=$(grep -c "checked and serving" "$out/server_b5_swaps.log" || true)
refused=$(grep -c "refused, version" "$out/server_b5_swaps.log" || true)
by_version=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["levels"][0]["ok_by_version"])' "$out/b5_swaps.json")
failed=$(python3 -c 'import json,sys; l=json.load(open(sys.argv[1]))["levels"][0]; print(l["sent"] - l["by_status"]["OK"])' "$out/b5_swaps.json")
p99=$(python3 -c 'import json,sys; a=json.load(open(sys.argv[1]))["levels"][0]["latency_ms"]["p99"]; b=json.load(open(sys.argv[2]))["levels"][0]["latency_ms"]["p99"]; print(f"{b:.1f} ms with swaps vs {a:.1f} ms without: {b / a:.2f}x")' "$out/b5_baseline.json" "$out/b5_swaps.json")
{
  echo "# B5 results ($(date -u +%Y-%m-%d), $(nproc) cores, request: $request, $rate requests/s = half of $capacity)"
  echo
  echo "## Baseline: no swaps, $window s"; echo; cat "$out/b5_baseline.md"; echo
  echo "## $swaps swaps (SIGHUP and \`adpro models load\`, alternately) and one broken version, $window s"; echo
  cat "$out/b5_swaps.md"; echo
  echo "- versions checked and swapped in (server log, the start included): $swapped"
  echo "- refusals in the server log: $refused"
  echo "- requests not answered OK during the swaps: $failed"
  echo "- p99: $p99"
  echo "- OK replies by model version: $by_version"
  echo "- the broken version's load reply: \`${broken_reply:0:300}\`"
} >"$out/b5.md"
echo "wrote $out/b5.md"
