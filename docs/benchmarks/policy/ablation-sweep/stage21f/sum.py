"""Successes of each configuration in a sweep-adp3.sh output folder (both blocks, copies 1+2)."""
import csv, glob, os, sys, collections
count = collections.Counter(); n = collections.Counter()
for f in glob.glob(os.path.join(sys.argv[1], "*", "results.csv")):
    block = os.path.basename(os.path.dirname(f))
    for r in csv.DictReader(open(f)):
        key = r["config"] if not block.startswith("noinc") else r["config"] + " (0-399)"
        count[key] += int(r["success"]); n[key] += 1
for k in sorted(count, key=lambda k: -count[k]):
    print(f"{count[k]:5d} / {n[k]:5d}  {k}")
