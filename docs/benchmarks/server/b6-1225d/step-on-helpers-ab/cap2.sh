#!/usr/bin/env bash
# Capacity A/B of two server builds: $1 = a build folder (holding server/adpro-server), $2 = tag.
# 10 s windows at c = 16 / 32: ADP-3 (the served policy), then DDPM-100 without INC and OG.
# CONFIG names a copy of deploy/server.yaml (kept in deploy/) to A/B a setting on one build.
set -euo pipefail
cd "$(dirname "$0")/../../../../.."
build=$1; tag=$2; out=${CAP_OUT:-/tmp/spinab}
taskset -c 0,1 $build/server/adpro-server --config ${CONFIG:-deploy/server.yaml} --domain 63 --service capab >$out/server_$tag.log 2>&1 &
srv=$!
sleep 1
common=(--domain 63 --service capab --profiles deploy/fastdds/same_host.xml --profile adpro_same_host --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 3 --duration 10 --concurrency 16,32)
build/release/client/adpro load "${common[@]}" --json $out/adp_$tag.json > $out/adp_$tag.md
build/release/client/adpro load "${common[@]}" --steps 100 --no-inc --no-og --json $out/ddpm_$tag.json > $out/ddpm_$tag.md
kill -TERM $srv; wait $srv || true
for k in adp ddpm; do tail -2 $out/${k}_$tag.md | awk -F'|' -v t="$tag $k" '{print t, "c", $3, "req/s", $11, "p50", $12, "batch", $19}'; done
