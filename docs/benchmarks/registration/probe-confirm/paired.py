"""Successes of each run of sweep.sh, paired with the served settings' (run "served").

/usr/bin/python3 paired.py OUT
Per run and configuration: successes on episodes 0-799 (the choice) and 800-1199, the
episodes gained and lost against "served", and the mean time per action over all blocks.
"""
import csv
import glob
import os
import statistics
import sys

out = sys.argv[1]


def load(name, first, config):
    path = os.path.join(out, f"{name}_f{first}", "results.csv")
    return {(r["copies"], r["seed"]): r for r in csv.DictReader(open(path)) if r["config"] == config}


names = sorted({os.path.basename(p).rsplit("_f", 1)[0] for p in glob.glob(os.path.join(out, "*_f0"))})
print("| run | configuration | 0-799 (gained, lost) | 800-1199 (gained, lost) | mean time per action |")
print("|---|---|---|---|---|")
for name in ["served"] + [n for n in names if n != "served"]:
    for config in ("registration", "adp3"):
        cells, times = [], []
        for blocks in ((0, 400), (800,)):
            total = gained = lost = 0
            for first in blocks:
                a, b = load("served", first, config), load(name, first, config)
                total += sum(r["success"] == "1" for r in b.values())
                gained += sum(b[k]["success"] == "1" and a[k]["success"] != "1" for k in a)
                lost += sum(a[k]["success"] == "1" and b[k]["success"] != "1" for k in a)
                times += [float(r["time_ms"]) for r in b.values()]
            cells.append(f"{total} (+{gained} −{lost})")
        print(f"| {name} | {config} | {cells[0]} | {cells[1]} | {statistics.mean(times):.2f} ms |")
