"""Where DDPM-100's rotation error lies: the turn about the world's vertical (yaw) against
the tilt of the answer's gripper axis, for a model on validation episodes (PyTorch),
and how it follows the grasp's slack (the held object's turn in the fingers).

  for i in $(seq 0 255); do build/release/tools/adpro-task --split validation --dump $i \
      --copies $((1 + i % 2)) --out DUMPS/$i; done
  /usr/bin/python3 rotation_split.py MODEL 256 DATA/validation DUMPS

DATA/validation is the shard folder of docs/place-twin.md (--copies mixed: episode i has
copies 1 + i % 2, as the dumps)."""
import math, os, sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../../../train"))
import torch
from adp import data as data_lib, model as model_lib
from adp.schedule import DdpmSchedule
import train as tr
import json


def ddpm100(model, val, ws, gripper):
    """PyTorch DDPM-100 answers (E,1,9) and their position / rotation errors, with `gripper`
    the clouds as the network reads them (canonical_gripper.py uses this too)."""
    c = model.config
    groups = (tr.precompute_groups(model, val["scene"], c["scene_groups"], c["scene_group_size"], "cpu"),
              tr.precompute_groups(model, gripper, c["gripper_groups"], c["gripper_group_size"], "cpu"))
    g = torch.Generator().manual_seed(1234)
    current = data_lib.current_action(val, ws["min"], ws["max"])
    action, _ = tr.sample_ddpm(model, DdpmSchedule(100, "cpu"), groups, val["instruction"], current, g)
    return (action, *data_lib.pose_errors(action, val, ws["min"], ws["max"]))


def quat_to_matrix(q):
    x, y, z, w = q
    return torch.tensor([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]], dtype=torch.float64)


def main():
    torch.set_num_threads(1)
    model_dir, count = sys.argv[1], int(sys.argv[2])
    model = model_lib.load(model_dir).eval()
    val, ws = data_lib.load_shards(sys.argv[3], count)
    action, pos, rot = ddpm100(model, val, ws, model.gripper_as_read(val["gripper"], data_lib.current_pose(val)))
    r = data_lib.rotation_from_6d(action[:, 0, 3:9].double())
    rt = data_lib.rotation_from_6d(val["target_rotation6d"].double())
    d = rt @ r.transpose(1, 2)  # world-frame difference: truth * answer^-1
    # tilt: the angle between the answer's and the truth's gripper z axes; yaw: the rest about world z
    zt, za = rt[:, :, 2], r[:, :, 2]
    tilt = torch.arccos((zt * za).sum(-1).clamp(-1, 1))
    signed = torch.atan2(d[:, 1, 0] - d[:, 0, 1], d[:, 0, 0] + d[:, 1, 1])  # truth minus answer, about z
    yaw = signed.abs()
    deg = lambda x: x.float() * 180 / math.pi
    for copies in (1, 2):
        m = val["copies"] == copies
        q = lambda x: [round(v, 2) for v in torch.quantile(deg(x[m]), torch.tensor([0.25, 0.5, 0.75])).tolist()]
        print(f"copies {copies}: rotation p25/50/75 {q(rot)}  yaw {q(yaw)}  tilt {q(tilt)}  "
              f"success {((pos[m] < 0.01) & (rot[m] < math.radians(10))).float().mean():.3f}")

    # The grasp's slack: gripper_T_object = inverse(world_T_gripper_target) * world_T_twin, a
    # turn about the gripper's z; from the episodes' own json (adpro-task --dump i --copies 1 + i % 2).
    slack = []
    for i in range(count):
        e = json.load(open(os.path.join(sys.argv[4], str(i), "episode.json")))
        assert e["seed"] == int(val["seed"][i]), (i, e["seed"], int(val["seed"][i]))
        g = quat_to_matrix(e["gripper_target"]["orientation_xyzw"])
        t = quat_to_matrix(e["objects"][e["target_object"]]["pose"]["orientation_xyzw"])
        s = g.T @ t
        slack.append(math.atan2(s[1, 0], s[0, 0]))
    slack = torch.tensor(slack, dtype=torch.float64)
    for copies in (1, 2):
        m = val["copies"] == copies
        a, b = deg(signed[m]).double(), deg(slack[m])
        corr = torch.corrcoef(torch.stack([a, b]))[0, 1].item()
        fit = (a * b).sum() / (b * b).sum()
        resid = (a - fit * b).abs().median().item()
        print(f"copies {copies}: corr(signed yaw error, grasp slack) {corr:.2f}, error ~ {fit:.2f} x slack, "
              f"median |error - fit| {resid:.2f} deg, median |slack| {b.abs().median():.2f}")


if __name__ == "__main__":
    main()
