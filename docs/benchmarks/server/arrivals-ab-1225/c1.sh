#!/usr/bin/env bash
# c = 1 A/B of engine.wait_for_arrivals: CONFIG names a copy of deploy/server.yaml (kept in deploy/) with it true;
# usage: CONFIG=... c1.sh 0 TAG SECONDS (the 0 is unused; outputs in /tmp/spinab)
set -euo pipefail
cd "$(dirname "$0")/../../../.."
mkdir -p /tmp/spinab
spin=$1; tag=$2; dur=${3:-25}
build=build/release
taskset -c 0,1 $build/server/adpro-server --config ${CONFIG:-deploy/server.yaml} --domain 63 --service spinab >/tmp/spinab/server_$tag.log 2>&1 &
srv=$!
sleep 1
$build/client/adpro load --domain 63 --service spinab --profiles deploy/fastdds/same_host.xml --profile adpro_same_host --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 3 --duration $dur --concurrency 1 --json /tmp/spinab/c1_$tag.json > /tmp/spinab/c1_$tag.md
kill -TERM $srv; wait $srv || true
tail -1 /tmp/spinab/c1_$tag.md | awk -F'|' -v t="$tag" '{print t, "req/s", $11, "p50", $12, "p99", $15, "reg", $17}'
