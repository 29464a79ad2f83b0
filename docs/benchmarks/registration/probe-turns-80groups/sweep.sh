#!/usr/bin/env bash
# probe_start_turns with the served model: the choice (validation 0-799) and its confirmation
# (validation 5200-5999); decision-rule.md says what decides.
#   bash docs/benchmarks/registration/probe-turns-80groups/sweep.sh choose|confirm TURNS OUT
set -euo pipefail
cd "$(dirname "$0")/../../../.."
stage="${1:?choose or confirm}"; turns="${2:?turns}"; out="${3:?out dir}"
first=0; [[ "$stage" == confirm ]] && first=5200
build/release/tools/adpro-eval --model models/adp-reference/1 --split validation --first "$first" --episodes 800 \
  --copies 1,2 --configs registration,adp3 --probe-start-turns "$turns" --out "$out/$stage-turns$turns" >/dev/null 2>&1
