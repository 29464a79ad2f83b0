#!/usr/bin/env bash
# Validation two-twin episodes where the probe's placement is taken half a turn off without the
# confirmation and the confirmation (0.815) fixes it: candidates for
# TwinChoiceTest.ThePlacementThatJustFitsIsConfirmedAgainstItsHalfTurn.
#   bash docs/benchmarks/predictor/stage21f/find_confirm.sh MODEL FIRST COUNT OUT   (OUT absolute or from the repository root)
set -euo pipefail
model=$1 first=$2 count=$3 out=$4
cd "$(dirname "$0")/../../../.."
eval=build/release/tools/adpro-eval
mkdir -p "$out"
$eval --model "$model" --split validation --first "$first" --episodes "$count" --copies 2 --configs registration --out "$out/off" >/dev/null 2>&1
$eval --model "$model" --split validation --first "$first" --episodes "$count" --copies 2 --configs registration --probe-start-confirm-below 0.815 --out "$out/on" >/dev/null 2>&1
/usr/bin/python3 - "$out" <<'PY'
import csv, sys
off = {r["seed"]: r for r in csv.DictReader(open(sys.argv[1] + "/off/results.csv"))}
on = {r["seed"]: r for r in csv.DictReader(open(sys.argv[1] + "/on/results.csv"))}
for seed, a in off.items():
    b = on[seed]
    if float(a["rotation_error_deg"]) > 90 and b["success"] == "1":
        print("episode", int(seed) - 1000000, "off", a["twin_choice"], a["probe_start_fitness"], a["rotation_error_deg"],
              "on", b["twin_choice"], b["rotation_error_deg"])
PY
