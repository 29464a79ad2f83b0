#!/usr/bin/env bash
# Validation sweep of the twin choice's knobs (one at a time around the served values), registration alone and ADP-10.
set -euo pipefail
# --inc-start 10: ADP-10 (M = 10), the policy served when this sweep ran; the server serves ADP-3 since 2026-12-24 (docs/policy.md).
cd "$(dirname "$0")/../../../../.."
model="${1:?model dir}"; out="${2:?out dir}"
mkdir -p "$out"
run() {  # name, flags...
  local name=$1; shift
  build/release/tools/adpro-eval --inc-start 10 --model "$model" --split validation --episodes 200 --copies 1,2 \
    --configs registration,adp10 "$@" --out "$out/$name" 2>/dev/null > "$out/$name.txt"
  echo "$name $(grep -E '^twin' "$out/$name.txt")"
  grep -E '^\| [12] ' "$out/$name.txt"
}
run served
run off --twin-choice false
for v in 0.03 0.06; do run disagreement_$v --twin-disagreement $v; done
for v in 0.10 0.18; do run crop_$v --twin-crop-radius $v; done
for v in 0.005 0.02; do run exclusion_$v --twin-exclusion $v; done
for v in 0.7 0.9; do run minfit_$v --twin-min-relative-fitness $v; done
for v in 5 20; do run probe_$v --twin-probe-steps $v; done
