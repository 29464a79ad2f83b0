#!/usr/bin/python3
"""Benchmark B1 (BENCHMARKS.md): adpro's registration vs Open3D's FGR on identical inputs.

Generates seeded synthetic pairs from the real scans with adpro-make-pairs, registers each
pair with adpro-register (FGR only, and FGR + Ceres refinement) and with Open3D's FGR
(same clouds, same normal and FPFH radii that adpro derived), plus the real bun0 -> bun4
pair against PCL's ground truth. Writes results.json, results.md and results.png.

Run with Debian's python (python3-open3d, python3-numpy, python3-matplotlib):
  /usr/bin/python3 bench/registration_b1.py --build build/release --out docs/benchmarks/registration
Open3D is a benchmark dependency only; it is never linked into adpro.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
import open3d as o3d

BUN_GT = np.array([[0.825336, 0, -0.564642, 0.037267],
                   [0, 1, 0, 0],
                   [0.564642, 0, 0.825336, 0.038325],
                   [0, 0, 0, 1]])


def rotation_error_deg(a, b):
    r = a[:3, :3].T @ b[:3, :3]
    return float(np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))))


def errors(pair, source_pts, estimate):
    gt = np.array(pair["target_T_source"])
    c = source_pts.mean(axis=0)
    at_gt = gt[:3, :3] @ c + gt[:3, 3]
    at_est = estimate[:3, :3] @ c + estimate[:3, 3]
    gt_pts = source_pts @ gt[:3, :3].T + gt[:3, 3]
    est_pts = source_pts @ estimate[:3, :3].T + estimate[:3, 3]
    tree = o3d.geometry.KDTreeFlann(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(gt_pts)))
    sym = np.mean([np.sqrt(tree.search_knn_vector_3d(p, 1)[2][0]) for p in est_pts])
    d = pair["diameter_m"]
    return {"rotation_deg": rotation_error_deg(gt, estimate),
            "translation_pct": float(100 * np.linalg.norm(at_est - at_gt) / d),
            "symmetric_pct": float(100 * sym / d)}


def run_adpro(exe, source, target, extra):
    out = subprocess.run([exe, source, target, "--json", "--points", "0"] + extra,
                         capture_output=True, text=True)
    if out.returncode != 0:
        return None, out.stderr.strip()
    return json.loads(out.stdout), None


def run_open3d(source_file, target_file, normal_radius, feature_radius):
    source = o3d.io.read_point_cloud(source_file)
    target = o3d.io.read_point_cloud(target_file)
    start = time.perf_counter()
    feats = []
    for cloud in (source, target):
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius, max_nn=30))
        feats.append(o3d.pipelines.registration.compute_fpfh_feature(
            cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=feature_radius, max_nn=100)))
    t_features = time.perf_counter()
    option = o3d.pipelines.registration.FastGlobalRegistrationOption()
    option.decrease_mu = True  # set explicitly (Open3D#4976)
    option.iteration_number = 64
    result = o3d.pipelines.registration.registration_fgr_based_on_feature_matching(
        source, target, feats[0], feats[1], option)
    end = time.perf_counter()
    return np.asarray(result.transformation), {"features": 1000 * (t_features - start),
                                               "fgr": 1000 * (end - t_features),
                                               "total": 1000 * (end - start)}


def success(e, pair, rot=5.0, trans_pct=2.0):
    if pair["symmetric"]:
        return e["symmetric_pct"] < trans_pct
    return e["rotation_deg"] < rot and e["translation_pct"] < trans_pct


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build/release", help="build folder with tools/adpro-register")
    ap.add_argument("--out", default="docs/benchmarks/registration")
    ap.add_argument("--pairs", type=int, default=20, help="pairs per base cloud")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "real"))
    args = ap.parse_args()

    tools = os.path.join(args.build, "tools")
    register = os.path.join(tools, "adpro-register")
    pair_dir = os.path.join(args.out, "pairs")
    os.makedirs(args.out, exist_ok=True)
    subprocess.run([os.path.join(tools, "adpro-make-pairs"), "--out", pair_dir, "--pairs", str(args.pairs),
                    "--seed", str(args.seed), "--data", args.data], check=True)
    manifest = json.load(open(os.path.join(pair_dir, "pairs.json")))

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    rows = []
    for pair in manifest["pairs"]:
        src = os.path.join(pair_dir, pair["source"])
        tgt = os.path.join(pair_dir, pair["target"])
        source_pts = np.asarray(o3d.io.read_point_cloud(src).points)
        row = {"name": pair["name"], "base": pair["base"], "symmetric": pair["symmetric"],
               "noise_pct": 100 * pair["noise_sigma_m"] / pair["diameter_m"],
               "keep": [pair["source_keep"], pair["target_keep"]]}
        for label, extra in (("adpro_fgr", ["--no-refine"]), ("adpro", [])):
            result, err = run_adpro(register, src, tgt, extra)
            if result is None:
                row[label] = {"error": err, "success": False}
                continue
            e = errors(pair, source_pts, np.array(result["transform"]))
            row[label] = dict(e, time_ms=result["time_ms"], fitness=result["fitness"],
                              success=success(e, pair),
                              refined_ok=(not pair["symmetric"] and e["rotation_deg"] < 1.0
                                          and e["translation_pct"] < 0.5))
            row["normal_radius_m"] = result["normal_radius_m"]
            row["feature_radius_m"] = result["feature_radius_m"]
        if "normal_radius_m" in row:
            t, times = run_open3d(src, tgt, row["normal_radius_m"], row["feature_radius_m"])
            e = errors(pair, source_pts, t)
            row["open3d_fgr"] = dict(e, time_ms=times, success=success(e, pair))
        rows.append(row)
        print(pair["name"], {k: (round(row[k].get("rotation_deg", -1), 2), row[k].get("success"))
                             for k in ("adpro_fgr", "adpro", "open3d_fgr") if k in row}, flush=True)

    # The real bun0 -> bun4 pair against PCL's ground truth.
    bun = {}
    data_bun0 = os.path.join(args.data, "bun0.pcd")
    data_bun4 = os.path.join(args.data, "bun4.pcd")
    for label, extra in (("adpro_fgr", ["--no-refine"]), ("adpro", [])):
        result, err = run_adpro(register, data_bun0, data_bun4, extra)
        if result is None:
            bun[label] = {"error": err}
            continue
        t = np.array(result["transform"])
        bun[label] = {"rotation_deg": rotation_error_deg(BUN_GT, t),
                      "translation_mm": float(1000 * np.linalg.norm(t[:3, 3] - BUN_GT[:3, 3])),
                      "time_ms": result["time_ms"]["total"]}
        bun["radii"] = (result["normal_radius_m"], result["feature_radius_m"])
    t, times = run_open3d(data_bun0, data_bun4, *bun["radii"])
    bun["open3d_fgr"] = {"rotation_deg": rotation_error_deg(BUN_GT, t),
                         "translation_mm": float(1000 * np.linalg.norm(t[:3, 3] - BUN_GT[:3, 3])),
                         "time_ms": times["total"]}

    summary = summarize(rows)
    summary["bun0_bun4"] = bun
    json.dump({"summary": summary, "pairs": rows}, open(os.path.join(args.out, "results.json"), "w"), indent=1)
    write_markdown(summary, os.path.join(args.out, "results.md"), args)
    plot(rows, os.path.join(args.out, "results.png"))
    print(json.dumps(summary, indent=1))


def summarize(rows):
    out = {}
    for group, select in (("asymmetric", lambda r: not r["symmetric"]), ("symmetric", lambda r: r["symmetric"])):
        sel = [r for r in rows if select(r)]
        g = {"pairs": len(sel)}
        for label in ("adpro_fgr", "adpro", "open3d_fgr"):
            res = [r[label] for r in sel if label in r]
            ok = [x for x in res if "error" not in x]
            g[label] = {
                "success": sum(1 for x in res if x.get("success")),
                "failed_with_error": len(res) - len(ok),
                "median_rotation_deg": float(np.median([x["rotation_deg"] for x in ok])) if ok else None,
                "median_translation_pct": float(np.median([x["translation_pct"] for x in ok])) if ok else None,
                "median_symmetric_pct": float(np.median([x["symmetric_pct"] for x in ok])) if ok else None,
                "median_time_ms": float(np.median([x["time_ms"]["total"] for x in ok])) if ok else None,
            }
            if label == "adpro" and ok:
                g[label]["refined_under_1deg_0.5pct"] = sum(1 for x in ok if x.get("refined_ok"))
                for part in ("features", "matching", "fgr", "refine"):
                    g[label]["median_%s_ms" % part] = float(np.median([x["time_ms"][part] for x in ok]))
        both = [r for r in sel if "error" not in r.get("adpro", {"error": 1}) and "open3d_fgr" in r]
        if both:
            g["median_time_ratio_adpro_over_open3d"] = float(np.median(
                [r["adpro"]["time_ms"]["total"] / r["open3d_fgr"]["time_ms"]["total"] for r in both]))
        out[group] = g
    return out


def write_markdown(summary, path, args):
    lines = ["# B1 registration results", "",
             "Produced by `/usr/bin/python3 bench/registration_b1.py --build %s --pairs %d --seed %d`."
             % (args.build, args.pairs, args.seed), "",
             "Success: rotation < 5 deg and centroid displacement < 2% of the diameter (symmetric milk box: "
             "mean distance to the nearest ground-truth point < 2%). Times are medians per pair, file loading "
             "excluded; Open3D uses the same clouds and the radii adpro derived.", ""]
    for group in ("asymmetric", "symmetric"):
        g = summary[group]
        lines += ["## %s pairs (%d)" % (group, g["pairs"]), "",
                  "| method | success | median rot (deg) | median transl (% diam) | median sym (% diam) | median time (ms) |",
                  "|---|---|---|---|---|---|"]
        for label in ("adpro_fgr", "adpro", "open3d_fgr"):
            x = g[label]
            fmt = lambda v: "-" if v is None else "%.3f" % v
            lines.append("| %s | %d / %d | %s | %s | %s | %s |" % (
                label, x["success"], g["pairs"], fmt(x["median_rotation_deg"]), fmt(x["median_translation_pct"]),
                fmt(x["median_symmetric_pct"]), fmt(x["median_time_ms"])))
        if "median_time_ratio_adpro_over_open3d" in g:
            lines += ["", "Median time ratio adpro (FGR + refine) / Open3D FGR: %.3f"
                      % g["median_time_ratio_adpro_over_open3d"]]
        if group == "asymmetric" and "refined_under_1deg_0.5pct" in g["adpro"]:
            lines += ["", "adpro refined under 1 deg and 0.5%% of the diameter: %d / %d"
                      % (g["adpro"]["refined_under_1deg_0.5pct"], g["pairs"])]
        lines.append("")
    b = summary["bun0_bun4"]
    lines += ["## bun0 -> bun4 (PCL's ground truth)", "", "| method | rot (deg) | transl (mm) | time (ms) |",
              "|---|---|---|---|"]
    for label in ("adpro_fgr", "adpro", "open3d_fgr"):
        x = b[label]
        if "error" in x:
            lines.append("| %s | error: %s | | |" % (label, x["error"]))
        else:
            lines.append("| %s | %.3f | %.3f | %.1f |" % (label, x["rotation_deg"], x["translation_mm"], x["time_ms"]))
    open(path, "w").write("\n".join(lines) + "\n")


def plot(rows, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no plot", file=sys.stderr)
        return
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for label, colour in (("open3d_fgr", "tab:red"), ("adpro_fgr", "tab:orange"), ("adpro", "tab:blue")):
        rot = [max(r[label]["rotation_deg"], 1e-3) for r in rows if not r["symmetric"] and label in r
               and "error" not in r[label]]
        axes[0].hist(np.log10(rot), bins=30, alpha=0.5, label=label, color=colour)
        t = [r[label]["time_ms"]["total"] for r in rows if label in r and "error" not in r[label]]
        axes[1].hist(t, bins=30, alpha=0.5, label=label, color=colour)
    axes[0].axvline(np.log10(5.0), color="k", ls="--")
    axes[0].set_xlabel("log10 rotation error (deg), asymmetric pairs")
    axes[1].set_xlabel("time per pair (ms)")
    for a in axes:
        a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    main()
