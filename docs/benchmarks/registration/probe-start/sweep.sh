#!/bin/bash
# Probe start on validation: min_fitness x crop margin, 400 episodes per copies value.
set -u
# --inc-start 10: ADP-10 (M = 10), the policy served when this sweep ran; the server serves ADP-3 since 2026-12-24 (docs/policy.md).
BIN=${BIN:-build/release/tools/adpro-eval}
OUT=${1:-/work/ps/sweep}
mkdir -p $OUT
run() { name=$1; shift; $BIN --inc-start 10 --split validation --episodes 400 --copies 1,2 --configs registration,adp10 "$@" --out $OUT/$name 2>/dev/null > $OUT/$name.txt; echo "$name $(grep 'probe start' $OUT/$name.txt)"; }
run off --probe-start false
for f in 0.5 0.6 0.7 0.8 0.9; do run f${f}_m0.03 --probe-start true --probe-start-min-fitness $f --probe-start-crop-margin 0.03; done
for m in 0.015 0.02 0.05; do run f0.7_m${m} --probe-start true --probe-start-min-fitness 0.7 --probe-start-crop-margin $m; done
