"""Checks that two runs gave the same answers, times aside.

  same_answers.py A.json[.gz] B.json[.gz]   adpro-bench-inc --json: every row's fields but *_ms
  same_answers.py A/results.csv[.gz] B/results.csv[.gz]   adpro-eval: every row's position and rotation error
  same_answers.py A.json[.gz] B.json[.gz]   adpro-bench-registration --json: every pair's fields but
                                            the times, to the 6 significant digits adpro-eval's CSV keeps

Prints how many rows differ (0 expected for a change that only makes things faster).
"""
import csv
import gzip
import json
import sys


def six_digits(v):
    if isinstance(v, float):
        return float(f"{v:.6g}")
    if isinstance(v, list):
        return [six_digits(x) for x in v]
    return v


def rows(path):
    opener = gzip.open if path.endswith(".gz") else open
    if path.endswith((".csv", ".csv.gz")):
        with opener(path, "rt") as f:
            return {(r["config"], r["copies"], r["seed"]): (r["position_error_m"], r["rotation_error_deg"], r["success"])
                    for r in csv.DictReader(f)}
    with opener(path, "rt") as f:
        data = json.load(f)
    if "pairs" in data:
        return {r["name"]: tuple(sorted((k, six_digits(v)) for k, v in r.items() if "ms" not in k and "time" not in k))
                for r in data["pairs"]}
    data = data["rows"]
    return {(r["copies"], r["seed"]): tuple(sorted((k, v) for k, v in r.items() if not k.endswith("_ms")))
            for r in data}


a, b = rows(sys.argv[1]), rows(sys.argv[2])
if a.keys() != b.keys():
    sys.exit(f"different rows: {len(a)} against {len(b)}")
differ = [k for k in a if a[k] != b[k]]
print(f"{len(differ)} of {len(a)} rows differ")
for k in differ[:10]:
    print(k, a[k], b[k])
sys.exit(1 if differ else 0)
