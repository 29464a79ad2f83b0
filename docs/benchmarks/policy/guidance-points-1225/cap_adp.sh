#!/usr/bin/env bash
# ADP-3 capacity of one build under a server YAML: 10 s windows at c = 16 / 32 (B6's payloads).
#   CONFIG=deploy/copy.yaml bash docs/benchmarks/policy/guidance-points-1225/cap_adp.sh TAG OUT
set -euo pipefail
cd "$(dirname "$0")/../../../.."
tag=$1; out=$2; mkdir -p "$out"
taskset -c 0,1 build/release/server/adpro-server --config "${CONFIG:-deploy/server.yaml}" --domain 64 --service capg >"$out/server_$tag.log" 2>&1 &
srv=$!
sleep 1
build/release/client/adpro load --domain 64 --service capg --profiles deploy/fastdds/same_host.xml --profile adpro_same_host \
  --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 3 --duration 10 --concurrency 16,32 \
  --json "$out/adp_$tag.json" >"$out/adp_$tag.md"
kill -TERM $srv; wait $srv || true
tail -2 "$out/adp_$tag.md" | awk -F'|' -v t="$tag" '{print t, "c", $3, "req/s", $11, "p50", $12, "batch", $19}'
