#!/usr/bin/env bash
# The probe's noise draws (probe_start_draws): the served policy with 1, 2, 3, 4 and 8 draws
# on validation episodes 0-399 (copies 1 and 2), then 1 and the served 4 on episodes 400-799
# and 800-1199 (not used to choose); the INC time of 1 and 4 with adpro-bench-inc (one
# thread), alternating, on episodes 0-399 and 400-799. Pair the runs with
# docs/benchmarks/registration/probe-start/paired.py OUT/val_1 OUT/val_4, and the paths with
# docs/benchmarks/registration/inc-paths-1224/paths.py OUT/inc_4_0_a.json.
# Usage: sweep.sh OUT   (from anywhere; needs the release build)
set -euo pipefail
# --inc-start 10: ADP-10 (M = 10), the policy served when this sweep ran; the server serves ADP-3 since 2026-12-24 (docs/policy.md).
cd "$(dirname "$0")/../../../.."
out="${1:?out dir}"; mkdir -p "$out"
yaml() {  # the served config with $1 draws
  sed "s/^  probe_start_draws: .*/  probe_start_draws: $1/" deploy/server.yaml > "$out/policy_$1.yaml"
  grep -q "^  probe_start_draws: $1$" "$out/policy_$1.yaml"
}
for k in 1 2 3 4 8; do
  yaml "$k"
  build/release/tools/adpro-eval --inc-start 10 --policy "$out/policy_$k.yaml" --split validation --episodes 400 --copies 1,2 \
    --configs registration,adp10 --out "$out/val_$k" > "$out/val_$k.log" 2>/dev/null
done
for first in 400 800; do
  for k in 1 4; do
    build/release/tools/adpro-eval --inc-start 10 --policy "$out/policy_$k.yaml" --split validation --first "$first" --episodes 400 \
      --copies 1,2 --configs registration,adp10 --out "$out/val${first}_$k" > "$out/val${first}_$k.log" 2>/dev/null
  done
done
for run in a b; do
  for k in 1 4; do
    for first in 0 400; do
      build/release/tools/adpro-bench-inc --model models/adp-reference/1 --first "$first" --episodes 400 --copies 1 2 \
        --threads 1 --policy-config "$out/policy_$k.yaml" --json "$out/inc_${k}_${first}_$run.json" > /dev/null
    done
  done
done
