#!/usr/bin/env bash
# Run with the experiment build of 2026-12-25 whose core/src/worker_pool.cc read its poll from
# ADPRO_SPIN_US (microseconds; the committed build polls 200 us and reads no variable).
# c=1 A/B of the helper spin: server with ADPRO_SPIN_US=$1, 25 s of adpro load at c=1.
set -euo pipefail
cd /work/main
spin=$1; tag=$2; dur=${3:-25}
build=build/release
ADPRO_SPIN_US=$spin taskset -c 0,1 $build/server/adpro-server --config deploy/server.yaml --domain 63 --service spinab >/tmp/spinab/server_$tag.log 2>&1 &
srv=$!
sleep 1
$build/client/adpro load --domain 63 --service spinab --profiles deploy/fastdds/same_host.xml --profile adpro_same_host --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 3 --duration $dur --concurrency 1 --json /tmp/spinab/c1_$tag.json > /tmp/spinab/c1_$tag.md
kill -TERM $srv; wait $srv || true
tail -1 /tmp/spinab/c1_$tag.md | awk -F'|' -v t="$tag" '{print t, "req/s", $11, "p50", $12, "p99", $15, "reg", $17}'
