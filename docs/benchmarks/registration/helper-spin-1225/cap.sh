#!/usr/bin/env bash
# Run with the experiment build of 2026-12-25 whose core/src/worker_pool.cc read its poll from
# ADPRO_SPIN_US (microseconds; the committed build polls 200 us and reads no variable).
set -euo pipefail
cd /work/main
spin=$1; tag=$2
build=build/release
ADPRO_SPIN_US=$spin taskset -c 0,1 $build/server/adpro-server --config deploy/server.yaml --domain 63 --service spinab >/tmp/spinab/server_$tag.log 2>&1 &
srv=$!
sleep 1
common=(--domain 63 --service spinab --profiles deploy/fastdds/same_host.xml --profile adpro_same_host --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 3 --duration 10 --concurrency 16,32)
$build/client/adpro load "${common[@]}" --json /tmp/spinab/adp_$tag.json > /tmp/spinab/adp_$tag.md
$build/client/adpro load "${common[@]}" --steps 100 --no-inc --no-og --json /tmp/spinab/ddpm_$tag.json > /tmp/spinab/ddpm_$tag.md
kill -TERM $srv; wait $srv || true
for k in adp ddpm; do tail -2 /tmp/spinab/${k}_$tag.md | awk -F'|' -v t="$tag $k" '{print t, "c", $3, "req/s", $11, "p50", $12}'; done
