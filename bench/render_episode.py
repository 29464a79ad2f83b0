#!/usr/bin/python3
"""A picture of one answer as a PNG: the PLY that `adpro denoise --save-scene` or
`adpro-sim-controller --save-dir` writes, drawn from two sides (perspective, top-down),
zoomed on the gripper, where the action puts it and, with the controller's JSON sidecar,
where it should have gone.

  /usr/bin/python3 bench/render_episode.py DIR/episode_7.ply [--json DIR/episode_7.json] [--out x.png]

Without --json, the sidecar beside the PLY (same name, .json) is read if there is one; without
--out, the PNG goes beside the PLY. Open3D reads the PLY, matplotlib draws it (Agg, offscreen):
Debian's python3-open3d, python3-numpy, python3-matplotlib, benchmark dependencies only.
Colours and frames: docs/pictures.md.
"""
import argparse
import json
import os
import textwrap

import numpy as np
import open3d as o3d

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

# The parts in file order with their colours (client/tools/scene_picture.h).
PARTS = [("scene", (150, 150, 150)), ("gripper_current", (40, 90, 230)), ("gripper_action", (20, 170, 60))]
LABELS = {"scene": "scene", "gripper_current": "gripper now", "gripper_action": "gripper at the action"}
PAD_M = 0.04        # around the gripper, the action and the target
MAX_SCENE = 2500    # scene points drawn in the zoomed box (keeps the PNG small)


def read_parts(ply_path, sidecar):
    cloud = o3d.io.read_point_cloud(ply_path)
    xyz = np.asarray(cloud.points)
    rgb = np.rint(np.asarray(cloud.colors) * 255).astype(int)
    if len(xyz) == 0 or len(rgb) != len(xyz):
        raise SystemExit(f"{ply_path}: no coloured points")
    parts = {}
    if sidecar and "parts" in sidecar:
        # The sidecar lists the parts in file order with their sizes.
        start = 0
        for p in sidecar["parts"]:
            parts[p["name"]] = xyz[start:start + p["points"]]
            start += p["points"]
        if start != len(xyz):
            raise SystemExit(f"{ply_path}: {len(xyz)} points, the sidecar's parts add up to {start}")
    else:
        for name, colour in PARTS:
            parts[name] = xyz[np.all(rgb == colour, axis=1)]
    for name, _ in PARTS:
        if len(parts.get(name, [])) == 0:
            raise SystemExit(f"{ply_path}: no {name} points (colours: docs/pictures.md)")
    return parts


def zoom_box(parts, marks):
    """The box around both grippers and the marked positions, padded; its xy square."""
    points = np.vstack([parts["gripper_current"], parts["gripper_action"]] + [m[None, :] for m in marks])
    low, high = points.min(axis=0) - PAD_M, points.max(axis=0) + PAD_M
    low[2] = min(low[2], -0.005)  # the table
    centre, half = (low[:2] + high[:2]) / 2, (high[:2] - low[:2]).max() / 2
    low[:2], high[:2] = centre - half, centre + half
    return low, high


def drawn_points(parts, low, high, seed=0):
    """Every point to draw, with its RGBA colour: the scene cut to the box and thinned."""
    scene = parts["scene"]
    scene = scene[np.all((scene >= low) & (scene <= high), axis=1)]
    if len(scene) > MAX_SCENE:
        scene = scene[np.random.default_rng(seed).choice(len(scene), MAX_SCENE, replace=False)]
    xyz, rgba = [], []
    for name, colour in PARTS:
        pts = scene if name == "scene" else parts[name]
        # The gripper as it is now hangs over the place: drawn see-through, so the action shows.
        alpha = {"scene": 0.5, "gripper_current": 0.35, "gripper_action": 0.9}[name]
        xyz.append(pts)
        rgba.append(np.tile([*(c / 255 for c in colour), alpha], (len(pts), 1)))
    return np.vstack(xyz), np.vstack(rgba)


def title(sidecar, ply_path):
    if not sidecar:
        return os.path.basename(ply_path)
    verdict = "SUCCESS" if sidecar["success"] else "MISS"
    lines = [f"{sidecar['split']} episode {sidecar['episode']} (seed {sidecar['seed']}, copies {sidecar['copies']}): "
             f"{verdict}, position error {100 * sidecar['position_error_m']:.1f} cm, "
             f"rotation error {sidecar['rotation_error_deg']:.1f}°",
             f"\"{sidecar['instruction']}\"; latency {sidecar['latency_ms']:.0f} ms; "
             + ("INC used" if sidecar["inc_used"] else "INC not used: " + (sidecar.get("inc_note") or "?"))]
    return "\n".join(textwrap.fill(line, 150) for line in lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ply")
    parser.add_argument("--json", help="the controller's sidecar (default: beside the PLY)")
    parser.add_argument("--out", help="the PNG (default: beside the PLY)")
    parser.add_argument("--dpi", type=int, default=100)
    args = parser.parse_args()
    stem = os.path.splitext(args.ply)[0]
    json_path = args.json or (stem + ".json" if os.path.exists(stem + ".json") else None)
    sidecar = None
    if json_path:
        with open(json_path) as f:
            sidecar = json.load(f)
    parts = read_parts(args.ply, sidecar)

    # Marks: where the action puts the gripper's origin and, known only to the controller,
    # where the ground truth puts it and where the instructed twin stands.
    action_centroid = parts["gripper_action"].mean(axis=0)
    marks = {}
    if sidecar:
        marks["gripper_target"] = np.array(sidecar["gripper_target"]["position"])
        marks["gripper_action"] = np.array(sidecar["gripper_action"]["position"])
        marks["instructed_twin"] = np.array(sidecar["instructed_twin"]["position"])
    low, high = zoom_box(parts, list(marks.values()) + [action_centroid])
    xyz, rgba = drawn_points(parts, low, high)

    fig = plt.figure(figsize=(12, 5.6))
    fig.suptitle(title(sidecar, args.ply), fontsize=10)
    # Perspective: one collection, so that matplotlib sorts every point by depth.
    ax3 = fig.add_subplot(1, 2, 1, projection="3d", proj_type="persp", focal_length=0.6)
    ax3.scatter(xyz[:, 0], xyz[:, 1], xyz[:, 2], c=rgba, s=2, depthshade=False, linewidths=0)
    ax3.set_xlim(low[0], high[0])
    ax3.set_ylim(low[1], high[1])
    ax3.set_zlim(low[2], high[2])
    ax3.set_box_aspect(high - low)
    ax3.view_init(elev=28, azim=-125)  # from behind the robot's left shoulder
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.tick_params(labelsize=7)
    ax3.set_title("perspective", fontsize=9)

    # Top-down: painted from the lowest point up, as seen from above.
    ax2 = fig.add_subplot(1, 2, 2)
    order = np.argsort(xyz[:, 2])
    ax2.scatter(xyz[order, 0], xyz[order, 1], c=rgba[order], s=3, linewidths=0)
    handles = [Line2D([], [], ls="", marker="o", color=np.array(c) / 255, label=LABELS[n]) for n, c in PARTS]
    if sidecar:
        t, a, w = marks["gripper_target"], marks["gripper_action"], marks["instructed_twin"]
        ax2.plot(*w[:2], marker="o", ms=14, mfc="none", mec="red", mew=1.5, ls="")
        ax2.plot(*t[:2], marker="+", ms=14, color="black", mew=2, ls="")
        ax2.plot(*a[:2], marker="x", ms=10, color="darkgreen", mew=2, ls="")
        if np.linalg.norm(a - t) > 0.01:
            ax2.annotate("", xy=t[:2], xytext=a[:2], arrowprops=dict(arrowstyle="->", color="black", lw=1, ls="--"))
        for z_marked, label, style in ((a, "action's gripper origin", dict(marker="x", color="darkgreen", mew=2)),
                                       (t, "ground truth gripper origin", dict(marker="+", color="black", mew=2)),
                                       (w, "instructed twin", dict(marker="o", mfc="none", mec="red", mew=1.5))):
            handles.append(Line2D([], [], ls="", ms=9, label=label, **style))
        for o in sidecar.get("objects", []):
            p = o["pose"]["position"]
            if low[0] <= p[0] <= high[0] and low[1] <= p[1] <= high[1]:
                # Beside the object (every shape is at most 11 cm across), below it where there is room.
                y = p[1] - 0.06 if p[1] - 0.06 > low[1] + 0.01 else p[1] + 0.06
                ax2.text(p[0], y, o["shape"], ha="center", va="center", fontsize=7, color="black",
                         bbox=dict(fc="white", alpha=0.7, lw=0, pad=1), clip_on=True, zorder=5)
    ax2.set_xlim(low[0], high[0])
    ax2.set_ylim(low[1], high[1])
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m), away from the robot")
    ax2.set_ylabel("y (m)")
    ax2.tick_params(labelsize=7)
    ax2.grid(True, lw=0.3)
    heights = (f" (gripper origin height: action {marks['gripper_action'][2]:.3f} m, "
               f"ground truth {marks['gripper_target'][2]:.3f} m)" if sidecar else "")
    ax2.set_title("top-down" + heights, fontsize=9)
    ax2.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    out = args.out or stem + ".png"
    fig.savefig(out, dpi=args.dpi)
    print(f"{out}: {os.path.getsize(out) / 1024:.0f} KB")


if __name__ == "__main__":
    main()
