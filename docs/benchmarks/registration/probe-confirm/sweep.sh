#!/usr/bin/env bash
# The probe's DDIM steps and the confirmation of a placement that just fits, on validation
# (docs/registration.md, "The probe's steps, and the placement confirmed"):
#   bash docs/benchmarks/registration/probe-confirm/sweep.sh OUT
# Each run: registration alone and the served ADP-3, 400 episodes per copies value, episode
# blocks 0-399, 400-799 (the choice) and 800-1199 (looked at after it). Then
#   /usr/bin/python3 docs/benchmarks/registration/probe-confirm/paired.py OUT
# prints each run's successes, paired with the served settings', and its mean time per action.
set -euo pipefail
out=${1:?usage: sweep.sh OUT}
eval_bin=${ADPRO_EVAL:-build/release/tools/adpro-eval}
mkdir -p "$out"
run() {  # name, then adpro-eval overrides
  local name=$1; shift
  for first in 0 400 800; do
    "$eval_bin" --split validation --first "$first" --episodes 400 --copies 1,2 \
      --configs registration,adp3 "$@" --out "$out/${name}_f$first" > "$out/${name}_f$first.log" 2>&1
  done
}
run served
for steps in 2 4 5 10; do run "probe_steps_$steps" --twin-probe-steps "$steps"; done
run confirm_0.815 --probe-start-confirm-below 0.815
for below in 0.81 0.825 0.85; do run "confirm_$below" --probe-start-confirm-below "$below"; done
for fitness in 0.825 0.85; do run "min_fitness_$fitness" --probe-start-confirm-below 0 --probe-start-min-fitness "$fitness"; done
