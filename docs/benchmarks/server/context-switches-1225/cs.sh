#!/usr/bin/env bash
# Voluntary context switches per server thread at c = 1, over 10 s of load.
# Run after building the release preset: bash docs/benchmarks/server/context-switches-1225/cs.sh (outputs in /tmp/spinab).
set -euo pipefail
mkdir -p /tmp/spinab; cd "$(dirname "$0")/../../../.."
build=build/release
taskset -c 0,1 $build/server/adpro-server --config deploy/server.yaml --domain 64 --service csab >/tmp/spinab/server_cs.log 2>&1 &
srv=$!
sleep 1
$build/client/adpro load --domain 64 --service csab --profiles deploy/fastdds/same_host.xml --profile adpro_same_host --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 2 --duration 16 --concurrency 1 --json /tmp/spinab/cs.json > /tmp/spinab/cs.md &
ld=$!
sleep 5
snap() { for t in /proc/$srv/task/*; do echo "$(basename $t):$(cat $t/comm) $(grep -E '^voluntary_ctxt_switches' $t/status | awk '{print $2}') $(grep -E '^nonvoluntary_ctxt_switches' $t/status | awk '{print $2}')"; done | sort; }
snap > /tmp/spinab/cs_a.txt; sleep 10; snap > /tmp/spinab/cs_b.txt
wait $ld; kill -TERM $srv; wait $srv || true
tail -1 /tmp/spinab/cs.md | awk -F'|' '{print "req/s", $11}'
paste /tmp/spinab/cs_a.txt /tmp/spinab/cs_b.txt | awk '{printf "%-16s vol %6d  invol %6d\n", $1, $5-$2, $6-$3}'
