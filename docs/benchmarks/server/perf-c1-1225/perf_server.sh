#!/usr/bin/env bash
# perf of adpro-server at c = 1 (15 s), flat profile by thread and symbol:
#   bash docs/benchmarks/server/perf-c1-1225/perf_server.sh OUT; perf report -i OUT/perf.data
set -euo pipefail
cd "$(dirname "$0")/../../../.."
out=${1:?out dir}; mkdir -p $out
taskset -c 0,1 build/release/server/adpro-server --config deploy/server.yaml --domain 73 --service adpro_pf > $out/server.log 2>&1 &
srv=$!
sleep 2
build/release/client/adpro load --domain 73 --service adpro_pf --profiles deploy/fastdds/same_host.xml --profile adpro_same_host \
  --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 3 --duration 3 --concurrency 1 > /dev/null
perf record -F 2000 -g -p $srv -o $out/perf.data -- sleep 15 > /dev/null 2>&1 &
pf=$!
build/release/client/adpro load --domain 73 --service adpro_pf --profiles deploy/fastdds/same_host.xml --profile adpro_same_host \
  --wait-ms 60000 --timeout-ms 30000 --no-progress --episodes 64 --warmup 0 --duration 14 --concurrency 1 --calls-csv $out/calls.csv > $out/load.md
wait $pf || true
kill $srv; wait $srv || true
cat $out/load.md
