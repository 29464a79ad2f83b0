#!/usr/bin/env bash
# The local answer refined on the search's crop (probe_start_search_crop_refine_min_fitness):
# the served policy with the threshold at 0 (off) and at each value below, on validation
# episodes 0-399 (copies 1 and 2), then off and the served value on episodes 400-799; the
# INC time of off and served with adpro-bench-inc (one thread), alternating.
# Usage: sweep.sh OUT   (from anywhere; needs the release build)
set -euo pipefail
# --inc-start 10: ADP-10 (M = 10), the policy served when this sweep ran; the server serves ADP-3 since 2026-12-24 (docs/policy.md).
cd "$(dirname "$0")/../../../.."
out="${1:?out dir}"; mkdir -p "$out"
yaml() {  # the served config with the threshold set to $1
  sed "s/^  probe_start_search_crop_refine_min_fitness: .*/  probe_start_search_crop_refine_min_fitness: $1/" \
    deploy/server.yaml > "$out/policy_$1.yaml"
  grep -q "^  probe_start_search_crop_refine_min_fitness: $1$" "$out/policy_$1.yaml"
}
for f in 0 0.65 0.7 0.75 0.8; do
  yaml "$f"
  build/release/tools/adpro-eval --inc-start 10 --policy "$out/policy_$f.yaml" --split validation --episodes 400 --copies 1,2 \
    --configs registration,adp10 --out "$out/val_$f" > "$out/val_$f.log" 2>/dev/null
done
for f in 0 0.75; do
  build/release/tools/adpro-eval --inc-start 10 --policy "$out/policy_$f.yaml" --split validation --first 400 --episodes 400 \
    --copies 1,2 --configs registration,adp10 --out "$out/val400_$f" > "$out/val400_$f.log" 2>/dev/null
done
for run in 1 2; do
  for f in 0 0.75; do
    build/release/tools/adpro-bench-inc --model models/adp-reference/1 --episodes 400 --copies 1 2 \
      --policy-config "$out/policy_$f.yaml" --json "$out/inc_${f}_$run.json" > /dev/null
  done
done
