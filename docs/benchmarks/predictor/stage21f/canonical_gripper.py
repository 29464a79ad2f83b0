"""DDPM-100 (PyTorch) of a model that reads the gripper cloud as given, on validation
episodes, with that cloud as given and moved into the gripper's frame at the reference pose
(model.in_gripper_frame): is that frame in distribution before any training in it?

  /usr/bin/python3 canonical_gripper.py MODEL 256 DATA/validation
"""
import math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import torch
from rotation_split import data_lib, model_lib, ddpm100

torch.set_num_threads(1)
model_dir, count = sys.argv[1], int(sys.argv[2])
model = model_lib.load(model_dir).eval()
val, ws = data_lib.load_shards(sys.argv[3], count)
framed = model_lib.in_gripper_frame(val["gripper"], *data_lib.current_pose(val), [0.5, 0.0, 0.26])
for name, gripper in (("as given", val["gripper"]), ("gripper frame", framed)):
    _, pos, rot = ddpm100(model, val, ws, gripper)
    for copies in (1, 2):
        m = val["copies"] == copies
        print(f"{name}, copies {copies}: success {((pos[m] < 0.01) & (rot[m] < math.radians(10))).float().mean():.3f} "
              f"median rotation {math.degrees(rot[m].median()):.2f} deg, position {pos[m].median() * 100:.2f} cm")
