#!/usr/bin/env bash
# Validation sweep of ADP-3's knobs and of its ablations' (stage 14, 2026-12-24): the steps
# from the registered start (M), ADP-3's guidance rate, without SGC's additive step, without
# OG's M, without INC's rate and step count. Episodes 0-399 and 400-799, copies 1 and 2.
#   bash docs/benchmarks/policy/ablation-sweep/sweep-adp3.sh MODEL OUT
set -euo pipefail
cd "$(dirname "$0")/../../../.."
model="${1:?model dir}"; out="${2:?out dir}"
eval_() { build/release/tools/adpro-eval --model "$model" --split validation --first "$1" --episodes 400 \
  --copies 1,2 --configs "$2" --out "$out/$3" 2>/dev/null >/dev/null; }
m=registration,adp10:inc_start=10,adp5:inc_start=5,adp3,adp2:inc_start=2,adp1:inc_start=1
a=adp3:guidance_rate=0.8,adp3:guidance_rate=0.9,adp3-nosgc:step_size=10,adp3-nosgc:step_size=20,adp3-nosgc:step_size=30,adp3-nosgc:step_size=45,adp3-noog,adp3-noog:inc_start=5,adp3-noog:inc_start=10
n=adp3-noinc:guidance_rate=0.7,adp3-noinc:guidance_rate=1.0,adp10-noinc:guidance_rate=0.9,adp10-noinc:guidance_rate=1.0,adp25-noinc:guidance_rate=0.8,adp25-noinc:guidance_rate=0.9,adp25-noinc:guidance_rate=1.0,adp50-noinc:guidance_rate=0.9,adp50-noinc:guidance_rate=1.0,adp100-noinc:guidance_rate=0.8,adp100-noinc:guidance_rate=0.9,adp100-noinc:guidance_rate=1.0
for first in 0 400; do
  eval_ "$first" "$m,$a" "steps-and-ablations-$first"
done
eval_ 0 "$n" noinc-steps-0
