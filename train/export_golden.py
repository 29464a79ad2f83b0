#!/usr/bin/python3
"""Golden inputs and outputs of a model for the C++ parity test (tests/core/predictor).

  /usr/bin/python3 train/export_golden.py --model models/adp-reference/1 \
      --episodes DATA/validation --out tests/data/predictor/golden.safetensors

Takes the first --batch validation episodes, random noisy actions and timesteps (seeded),
and records encode's context tokens and step's eps and width, computed with the reference
(stable-sort) grouping. For a model with proprioception the gripper's pose (as an action,
"current") is an input too, and is written; for one that reads the gripper cloud in the
gripper's frame, that pose as gripper_position (B,3) and gripper_rotation (B,3,3).
"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from adp import data as data_lib  # noqa: E402
from adp import model as model_lib  # noqa: E402
from adp import safetensors_io  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--episodes", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    torch.manual_seed(args.seed)
    model = model_lib.load(args.model)
    data, _ = data_lib.load_shards(args.episodes, args.batch)
    cfg = model.config
    scene, gripper, instruction = data["scene"], data["gripper"], data["instruction"]
    current = data_lib.current_action(data, cfg["workspace"]["min"], cfg["workspace"]["max"])
    a_t = torch.randn(args.batch, cfg["horizon"], cfg["action_dim"])
    t = torch.randint(0, 100, (args.batch,))
    with torch.no_grad():
        pose = data_lib.current_pose(data)
        context = model.encode(scene, gripper, instruction, current, pose)
        eps, width = model.step(context, a_t, t)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    safetensors_io.write(args.out, {
        "scene": scene.numpy(), "gripper": gripper.numpy(), "instruction": instruction.numpy(),
        "action": a_t.numpy(), "timestep": t.numpy().astype(np.int64),
        "tokens": context["tokens"].numpy(), "eps": eps.numpy(), "width": width.numpy(),
        **({"current": current.numpy()} if cfg.get("proprioception", False) else {}),
        **({"gripper_position": pose[0].numpy(), "gripper_rotation": pose[1].numpy()}
           if cfg.get("gripper_frame_origin_m") is not None else {})},
        {"model": args.model, "seed": args.seed})
    print(f"wrote {args.out}: batch {args.batch}, eps[0] = {eps[0, 0].tolist()}")


if __name__ == "__main__":
    main()
