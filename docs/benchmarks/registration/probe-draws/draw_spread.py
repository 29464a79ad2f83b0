#!/usr/bin/python3
"""How far a probe's noise draws scatter, in PyTorch (the exported weights, the shards that
adpro-task writes): K DDIM draws of `steps` steps per validation episode, then per copies
value the first draw's median position and rotation error, the rotation error split into
tilt and the turn about the vertical, the best of the K draws' rotation error, and the
mean of 2, 4, ... K draws (positions averaged, rotations by the orthonormalized mean).

  /usr/bin/python3 draw_spread.py --model models/adp-reference/1 --data /work/data/validation \
      --draws 8 --episodes 1024

Its DDIM timesteps (T - 10, T - 20, ..., 0) are not the C++ probe's exactly: a statistic of
the network's spread, not a replay of the server's probe.
"""
import argparse
import math
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../../../train"))
from adp import data as data_lib  # noqa: E402
from adp import model as model_lib  # noqa: E402
from adp.schedule import DdpmSchedule  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--data", required=True, help="folder of validation shards")
    ap.add_argument("--draws", type=int, default=8)
    ap.add_argument("--episodes", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    torch.set_num_threads(1)
    model = model_lib.load(args.model)
    val, ws = data_lib.load_shards(args.data, limit=args.episodes)
    e, k = val["scene"].shape[0], args.draws
    schedule = DdpmSchedule(100)
    with torch.no_grad():
        ctx = model.encode(val["scene"], val["gripper"], val["instruction"])
        rep = lambda t: t.repeat_interleave(k, 0)  # noqa: E731
        ctx = {"tokens": rep(ctx["tokens"]), "instruction_cond": rep(ctx["instruction_cond"]),
               "keys": [rep(t) for t in ctx["keys"]], "values": [rep(t) for t in ctx["values"]]}
        x = torch.randn((e * k, 1, 9), generator=torch.Generator().manual_seed(args.seed))
        stride = schedule.steps // args.steps
        ts = list(range(schedule.steps - stride, -1, -stride))
        for i, t in enumerate(ts):
            eps, _ = model.step(ctx, x, torch.full((e * k,), t, dtype=torch.long))
            ab = schedule.abar[t].item()
            ab_prev = schedule.abar[ts[i + 1]].item() if i + 1 < len(ts) else 1.0
            x0 = ((x - math.sqrt(1 - ab) * eps) / math.sqrt(ab)).clamp(-1, 1)
            eps = (x - math.sqrt(ab) * x0) / math.sqrt(1 - ab)
            x = math.sqrt(ab_prev) * x0 + math.sqrt(1 - ab_prev) * eps
    repeated = {name: v.repeat_interleave(k, 0) for name, v in val.items()}
    pos, rot = data_lib.pose_errors(x, repeated, ws["min"], ws["max"])
    pos, rot = pos.view(e, k), rot.view(e, k) * 180 / math.pi
    r = data_lib.rotation_from_6d(x[:, 0, 3:9].double()).view(e, k, 3, 3)
    r_true = data_lib.rotation_from_6d(val["target_rotation6d"].double())
    rel = r[:, 0] @ r_true.transpose(1, 2)  # world frame
    tilt = torch.arccos(rel[:, 2, 2].clamp(-1, 1)) * 180 / math.pi
    turn = torch.atan2(rel[:, 1, 0] - rel[:, 0, 1], rel[:, 0, 0] + rel[:, 1, 1]).abs() * 180 / math.pi
    means = {}
    m = 2
    while m <= k:
        u, _, vh = torch.linalg.svd(r[:, :m].mean(1))
        d = torch.det(u @ vh)
        fix = torch.diag_embed(torch.stack([torch.ones_like(d), torch.ones_like(d), d], -1))
        rbar = u @ fix @ vh
        action = torch.cat([x[:, 0, :3].view(e, k, 3)[:, :m].mean(1), rbar[..., :, 0].float(), rbar[..., :, 1].float()],
                           -1).unsqueeze(1)
        p_m, r_m = data_lib.pose_errors(action, val, ws["min"], ws["max"])
        means[m] = (p_m, r_m * 180 / math.pi)
        m *= 2
    for copies in (1, 2):
        sel = val["copies"] == copies
        p, q = pos[sel], rot[sel]
        success = ((p[:, 0] < 0.01) & (q[:, 0] < 10)).float().mean() * 100
        print(f"copies {copies} ({int(sel.sum())} episodes), first draw: position {100 * p[:, 0].median():.2f} cm, "
              f"rotation {q[:, 0].median():.1f} deg (tilt {tilt[sel].median():.1f}, turn about the vertical "
              f"{turn[sel].median():.1f}), success {success:.1f}%; best of {k} draws' rotation "
              f"{q.min(1).values.median():.1f} deg; first draw > 4 cm off {int((p[:, 0] > 0.04).sum())}, "
              f"of them another draw < 2 cm {int(((p[:, 0] > 0.04) & (p < 0.02).any(1)).sum())}")
        for m, (p_m, r_m) in means.items():
            ok = ((p_m[sel] < 0.01) & (r_m[sel] < 10)).float().mean() * 100
            print(f"  mean of {m} draws: position {100 * p_m[sel].median():.2f} cm, rotation "
                  f"{r_m[sel].median():.1f} deg, success {ok:.1f}%")


if __name__ == "__main__":
    main()
