"""Paired comparison of two adpro-eval runs on the same episodes.

/usr/bin/python3 paired.py BEFORE_DIR AFTER_DIR [CONFIG ...]

For each configuration (default: every one in both runs) and copies value: successes
before -> after, the episodes gained and lost, and the exact two-sided McNemar p-value;
then the median rotation error of each run.
"""
import csv
import math
import statistics
import sys


def load(d):
    rows = {}
    for r in csv.DictReader(open(d + "/results.csv")):
        rows[(r["config"], r["copies"], r["seed"])] = r
    return rows


a, b = load(sys.argv[1]), load(sys.argv[2])
configs = sys.argv[3:] or sorted({k[0] for k in a} & {k[0] for k in b})
print("| configuration | copies | before | after | gained | lost | p (McNemar) | median rotation before / after |")
print("|---|---|---|---|---|---|---|---|")
for cfg in configs:
    for c in sorted({k[1] for k in a if k[0] == cfg}):
        keys = [k for k in a if k[0] == cfg and k[1] == c and k in b]
        sa = [a[k]["success"] == "1" for k in keys]
        sb = [b[k]["success"] == "1" for k in keys]
        gain = sum(1 for x, y in zip(sa, sb) if y and not x)
        loss = sum(1 for x, y in zip(sa, sb) if x and not y)
        n = gain + loss
        p = min(1.0, 2 * sum(math.comb(n, i) for i in range(min(gain, loss) + 1)) / 2 ** n) if n else 1.0
        rot = lambda rows: statistics.median(float(rows[k]["rotation_error_deg"]) for k in keys)
        print(f"| {cfg} | {c} | {sum(sa)} | {sum(sb)} | +{gain} | −{loss} | {p:.3f} | {rot(a):.1f}° / {rot(b):.1f}° |")
