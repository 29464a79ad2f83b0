"""DDPM-100 (PyTorch) of a model that reads the gripper cloud as given, on validation
episodes, with that cloud as given and moved into the gripper's frame at the reference pose
(model.in_gripper_frame): is that frame in distribution before any training in it?

  /usr/bin/python3 canonical_gripper.py MODEL 256 DATA/validation
"""
import math, os, sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../../../train"))
import torch
from adp import data as data_lib, model as model_lib
from adp.schedule import DdpmSchedule
import train as tr

torch.set_num_threads(1)
model_dir, count = sys.argv[1], int(sys.argv[2])
model = model_lib.load(model_dir).eval()
val, ws = data_lib.load_shards(sys.argv[3], count)
c = model.config
framed = model_lib.in_gripper_frame(val["gripper"], *data_lib.current_pose(val), [0.5, 0.0, 0.26])
for name, gripper in (("as given", val["gripper"]), ("gripper frame", framed)):
    groups = (tr.precompute_groups(model, val["scene"], c["scene_groups"], c["scene_group_size"], "cpu"),
              tr.precompute_groups(model, gripper, c["gripper_groups"], c["gripper_group_size"], "cpu"))
    g = torch.Generator().manual_seed(1234)
    current = data_lib.current_action(val, ws["min"], ws["max"])
    action, _ = tr.sample_ddpm(model, DdpmSchedule(100, "cpu"), groups, val["instruction"], current, g)
    pos, rot = data_lib.pose_errors(action, val, ws["min"], ws["max"])
    for copies in (1, 2):
        m = val["copies"] == copies
        print(f"{name}, copies {copies}: success {((pos[m] < 0.01) & (rot[m] < math.radians(10))).float().mean():.3f} "
              f"median rotation {math.degrees(rot[m].median()):.2f} deg, position {pos[m].median() * 100:.2f} cm")
