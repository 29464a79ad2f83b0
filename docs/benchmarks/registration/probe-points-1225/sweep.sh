#!/usr/bin/env bash
# probe_start_points with the served model: the choice (validation 8000-8799) and its
# confirmation (validation 9000-9799); decision-rule.md says what decides.
#   bash docs/benchmarks/registration/probe-points-1225/sweep.sh choose|confirm POINTS OUT
set -euo pipefail
cd "$(dirname "$0")/../../../.."
stage="${1:?choose or confirm}"; points="${2:?points}"; out="${3:?out dir}"
first=8000; [[ "$stage" == confirm ]] && first=9000
build/release/tools/adpro-eval --model models/adp-reference/1 --split validation --first "$first" --episodes 800 \
  --copies 1,2 --configs registration,adp3 --probe-start-points "$points" --out "$out/$stage-points$points" >/dev/null 2>&1
