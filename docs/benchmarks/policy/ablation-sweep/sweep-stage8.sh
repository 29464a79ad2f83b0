#!/usr/bin/env bash
# Validation sweep of every knob with a candidate model (stage 8): the served rate is 0.7, so its neighbours on both sides.
set -euo pipefail
# --inc-start 10: ADP-10 (M = 10), the policy served when this sweep ran; the server serves ADP-3 since 2026-12-24 (docs/policy.md).
cd /work/main
model="${1:?model dir}"; out="${2:?out dir}"
build/release/tools/adpro-eval --inc-start 10 --model "$model" --split validation --episodes 200 --copies 1,2 \
  --configs registration,ddpm100,ddim10,adp10,adp10:guidance_rate=0.5,adp10:guidance_rate=0.6,adp10:guidance_rate=0.8,adp10:guidance_rate=0.9,adp5,adp10:inc_start=20,adp10-nosgc:step_size=20,adp10-nosgc:step_size=25,adp10-nosgc:step_size=30,adp10-nosgc:step_size=35,adp10-nosgc:step_size=45,adp10-noinc:guidance_rate=0.6,adp10-noinc:guidance_rate=0.7,adp10-noinc:guidance_rate=0.8,adp10-noinc:guidance_rate=0.9,adp10-noinc:guidance_rate=1.0,adp10-noog:inc_start=10,adp10-noog:inc_start=20,adp10-noog:inc_start=40 \
  --out "$out" 2>/dev/null
