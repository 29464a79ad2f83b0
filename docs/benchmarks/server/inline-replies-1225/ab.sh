#!/usr/bin/env bash
# A/B of the experiment build that wrote replies on the completing thread (ADPRO_INLINE_REPLIES=1;
# not in the committed code): $1 tag, $2 = 1 for inline replies. 25 s at c = 1, 10 s at c = 32.
set -euo pipefail
cd "$(dirname "$0")/../../../.."
tag=$1; out=/tmp/inl; mkdir -p $out
if [[ "$2" == 1 ]]; then export ADPRO_INLINE_REPLIES=1; else unset ADPRO_INLINE_REPLIES; fi
taskset -c 0,1 build/release/server/adpro-server --config deploy/server.yaml --domain 66 --service inl >$out/server_$tag.log 2>&1 &
srv=$!
unset ADPRO_INLINE_REPLIES
sleep 1
P=(--domain 66 --service inl --profiles deploy/fastdds/same_host.xml --profile adpro_same_host --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64)
build/release/client/adpro load "${P[@]}" --warmup 3 --duration 25 --concurrency 1 > $out/c1_$tag.md
build/release/client/adpro load "${P[@]}" --warmup 3 --duration 10 --concurrency 32 > $out/c32_$tag.md
kill -TERM $srv; wait $srv || true
for k in c1 c32; do tail -1 $out/${k}_$tag.md | awk -F'|' -v t="$tag $k" '{print t, "req/s", $11, "p50", $12, "p99", $15, "server", $16, "reg", $17, "overhead", $18}'; done
