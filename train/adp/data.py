"""Place-twin episodes written by `adpro-task` (safetensors shards), and the action encoding
the model is trained on: [normalized position (3), 6-D rotation (6)]."""
import glob
import json
import os

import numpy as np
import torch

from . import safetensors_io


def load_shards(folder, limit=None):
    paths = sorted(glob.glob(os.path.join(folder, "shard-*.safetensors")))
    if not paths:
        raise FileNotFoundError(f"no shard-*.safetensors in {folder} (run adpro-task first)")
    parts, workspace = [], None
    for path in paths:
        tensors, metadata = safetensors_io.read(path)
        workspace = json.loads(metadata["workspace"])
        parts.append(tensors)
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    if limit is not None:
        data = {k: v[:limit] for k, v in data.items()}
    return {k: torch.from_numpy(v) for k, v in data.items()}, workspace


def target_action(data, workspace_min, workspace_max):
    """(E, 1, 9) normalized target actions (horizon 1: the place keypose)."""
    return pose_action(data["target_position"], data["target_rotation6d"], workspace_min, workspace_max).unsqueeze(1)


def current_action(data, workspace_min, workspace_max):
    """(E, 9) the gripper's pose when the observation was taken, encoded as the actions are
    (the input of a model with proprioception; core's ActionFromPose)."""
    return pose_action(data["current_position"], data["current_rotation6d"], workspace_min, workspace_max)


def current_pose(data):
    """The gripper's pose when the observation was taken: position (E,3) and world_R_gripper
    (E,3,3), float32 (model.in_gripper_frame's arguments)."""
    return data["current_position"], rotation_from_6d(data["current_rotation6d"].double()).float()


def pose_action(position_m, rotation6d, workspace_min, workspace_max):
    lo = torch.tensor(workspace_min, dtype=torch.float32)
    hi = torch.tensor(workspace_max, dtype=torch.float32)
    return torch.cat([(2 * (position_m - lo) / (hi - lo) - 1).clamp(-1, 1), rotation6d], dim=1)


def rotation_from_6d(r6):
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (columns x, y, z), as in core/geometry."""
    a1, a2 = r6[..., 0:3], r6[..., 3:6]
    x = torch.nn.functional.normalize(a1, dim=-1)
    z = torch.nn.functional.normalize(torch.cross(x, a2, dim=-1), dim=-1)
    y = torch.cross(z, x, dim=-1)
    return torch.stack([x, y, z], dim=-1)


def pose_errors(action, data, workspace_min, workspace_max):
    """Position error (m) and rotation error (rad) of normalized actions (E,1,9)."""
    lo = torch.tensor(workspace_min, dtype=torch.float32)
    hi = torch.tensor(workspace_max, dtype=torch.float32)
    position = (action[:, 0, :3].clamp(-1, 1) + 1) / 2 * (hi - lo) + lo
    position_error = (position - data["target_position"]).norm(dim=1)
    r = rotation_from_6d(action[:, 0, 3:9].double())
    r_true = rotation_from_6d(data["target_rotation6d"].double())
    cos = ((r.transpose(1, 2) @ r_true).diagonal(dim1=1, dim2=2).sum(-1) - 1) / 2
    return position_error, torch.arccos(cos.clamp(-1, 1)).float()
