#!/usr/bin/python3
"""INC's time per request by path, and each local step of the probe start on that path.

  /usr/bin/python3 paths_by_step.py INC.json

INC.json: `adpro-bench-inc --model M ... --json INC.json`. Paths: the probe's placement taken
("taken"), the turns and other draws' screening taken ("turnpath"), the local answer on the
search's crop ("crop"), and the searches with descriptors ("other"). Per path the medians of
the whole INC and of its steps (TwinChoiceReport's placement_ms, turns_ms, search_crop_ms),
then the mean, percentiles and count over 20 ms of all requests.
"""
import json
import statistics as st
import sys

rows = json.load(open(sys.argv[1]))["rows"]


def quantile(values, p):
    values = sorted(values)
    return values[min(len(values) - 1, int(p * len(values)))]


def show(name, rs):
    if not rs:
        return
    steps = {k: round(st.median([r[k] for r in rs]), 2)
             for k in ["inc_ms", "probe_ms", "placement_ms", "turns_ms", "search_crop_ms"]}
    print(f"{name:10s} {len(rs):4d}", steps, "sum", round(sum(r["inc_ms"] for r in rs)))


show("taken", [r for r in rows if r["twin_choice"] == "probe_refined" and r["turns_ms"] == 0])
show("turnpath", [r for r in rows if r["twin_choice"] == "probe_refined" and r["turns_ms"] > 0])
show("crop", [r for r in rows if r["search_crop_refined"]])
show("other", [r for r in rows if not r["search_crop_refined"] and r["twin_choice"] != "probe_refined"])
v = [r["inc_ms"] for r in rows]
print("n", len(v), "mean", round(st.mean(v), 2), "p50", round(quantile(v, .5), 2), "p90", round(quantile(v, .9), 2),
      "p95", round(quantile(v, .95), 2), "p99", round(quantile(v, .99), 2), "over20", sum(x > 20 for x in v))
