"""Where INC's time goes, by the path each request took.

/usr/bin/python3 paths.py INC.json [EVAL_DIR]
  INC.json: adpro-bench-inc --model M --json INC.json
  EVAL_DIR: adpro-eval --configs registration on the same episodes and copies (its
            results.csv), to add each path's successes (the rows are joined on copies and seed)

Prints, per path (the twin choice's outcome and which searches ran), the request count,
the median INC time, the share of all INC time and how many took more than 20 ms (and,
with EVAL_DIR, how many of the registration's answers succeed); then the mean, p50, p90,
p95, p99 and how many requests took more than 20 ms.
"""
import csv
import json
import statistics
import sys
from collections import defaultdict

rows = json.load(open(sys.argv[1]))["rows"]


def path(r):
    if r["twin_choice"] == "probe_refined":
        return "probe start, turned" if r["probe_turned"] else "probe start (the placement refined)"
    if r.get("search_crop_refined"):
        near = "local answer on the search's crop"
    else:
        near = "near the probe kept" if r["near_probe_kept"] else "near the probe failed, whole scene"
    extra = [name for name, on in (("twin search", r["twin_searched"]), ("turn check", r["turn_checked"])) if on]
    return f"{r['twin_choice']}: {near}" + (" + " + " + ".join(extra) if extra else "")


success = None
if len(sys.argv) > 2:
    success = {(int(e["copies"]), int(e["seed"])): int(e["success"])
               for e in csv.DictReader(open(f"{sys.argv[2]}/results.csv")) if e["config"] == "registration"}

groups = defaultdict(list)
for r in rows:
    groups[path(r)].append(r)
total = sum(r["inc_ms"] for r in rows)
header = "| path | requests | INC p50 ms | share of INC time | over 20 ms |" + (" registration succeeds |" if success else "")
print(header)
print("|" + "---|" * (header.count("|") - 1))
for name, group in sorted(groups.items(), key=lambda kv: -sum(r["inc_ms"] for r in kv[1])):
    times = [r["inc_ms"] for r in group]
    line = (f"| {name} | {len(times)} | {statistics.median(times):.1f} | {100 * sum(times) / total:.0f}% | "
            f"{sum(t > 20 for t in times)} |")
    if success:
        line += f" {sum(success[(r['copies'], r['seed'])] for r in group)} |"
    print(line)
x = sorted(r["inc_ms"] for r in rows)
n = len(x)
print(f"\n{n} requests: mean {statistics.mean(x):.2f} ms, p50 {x[n // 2]:.2f}, p90 {x[int(n * .9)]:.2f}, "
      f"p95 {x[int(n * .95)]:.2f}, p99 {x[int(n * .99)]:.2f}; over 20 ms: {sum(v > 20 for v in x)}")
