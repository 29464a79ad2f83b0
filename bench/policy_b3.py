#!/usr/bin/python3
"""Benchmark B3's figure: success against denoising steps, from adpro-eval's results.json.

  build/release/tools/adpro-eval --split test --episodes 500 --copies 1,2 --configs ... --out DIR
  /usr/bin/python3 bench/policy_b3.py DIR        # writes DIR/success_vs_steps.png

matplotlib (Debian's python3-matplotlib) is a benchmark dependency only.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    folder = sys.argv[1]
    with open(os.path.join(folder, "results.json")) as f:
        rows = json.load(f)["rows"]
    copies_values = sorted({r["copies"] for r in rows})
    fig, axes = plt.subplots(1, len(copies_values), figsize=(6 * len(copies_values), 4.5), squeeze=False)
    for ax, copies in zip(axes[0], copies_values):
        subset = [r for r in rows if r["copies"] == copies]
        families = {}
        for r in subset:
            name = r["config"]
            family = "".join(ch for ch in name.split("-")[0] if not ch.isdigit())
            suffix = "-".join(name.split("-")[1:])
            key = family + ("-" + suffix if suffix else "")
            families.setdefault(key, []).append(r)
        for key, points in sorted(families.items()):
            points.sort(key=lambda r: r["steps"])
            steps = [r["steps"] for r in points]
            success = [100 * r["success"] for r in points]
            low = [100 * (r["success"] - r["success_low"]) for r in points]
            high = [100 * (r["success_high"] - r["success"]) for r in points]
            ax.errorbar(steps, success, yerr=[low, high], marker="o", capsize=3, label=key)
        ax.set_xscale("log")
        ax.set_xlabel("denoising steps")
        ax.set_ylabel("success (%), 1 cm / 10 deg, 95% interval")
        ax.set_title(f"place-twin, copies = {copies}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    out = os.path.join(folder, "success_vs_steps.png")
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
