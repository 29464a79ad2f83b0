#!/usr/bin/env bash
# Validation sweep of the turn choice's two knobs, each moved alone around 90 deg / 0.8 (registration, adp10).
set -uo pipefail
# --inc-start 10: ADP-10 (M = 10), the policy served when this sweep ran; the server serves ADP-3 since 2026-12-24 (docs/policy.md).
cd /work/main
model="${1:-models/adp-reference/1}"; out="${2:-/work/turn_sweep}"
mkdir -p "$out"
run() { local name="$1"; shift
  build/release/tools/adpro-eval --inc-start 10 --model "$model" --split validation --episodes 200 --copies 1,2 --configs registration,adp10 "$@" --out "$out/$name" 2>/dev/null > "$out/$name.txt"
  echo "$name $(grep 'twin choice' "$out/$name.txt")"; grep -E "^\| [12] \| (registration|adp10) " "$out/$name.txt"; }
for d in 45 60 120 150; do run "deg$d" --twin-turn-disagreement $d; done
for f in 0.6 0.7 0.9; do run "fit$f" --twin-turn-min-relative-fitness $f; done
