#!/usr/bin/python3
"""Train the reference noise predictor on place-twin and export it for adpro-server.

  /usr/bin/python3 train/train.py --train DATA/train --validation DATA/validation \
      --out models/adp-reference/1 --minutes 45 --seed 0

Writes model.safetensors (F32, the EMA weights), config.json (architecture, sizes,
workspace, schedule, provenance) and training_curve.png into --out. Debian's python3-torch
on CPU, or `--device cuda` on an accelerator (train/device/README.md); not part of the
server or of CI.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from adp import data as data_lib  # noqa: E402
from adp import model as model_lib  # noqa: E402
from adp import safetensors_io  # noqa: E402
from adp.schedule import DdpmSchedule  # noqa: E402


# The sizes a from-scratch network may be given (--arch); the C++ forward pass reads each
# from config.json.
SIZE_KEYS = ("dim", "heads", "ffn_dim", "context_layers", "step_layers", "point_hidden", "point_dim",
             "scene_groups", "scene_group_size", "gripper_groups", "gripper_group_size")


def precompute_groups(model, points, count, k, device, chunk=256):
    """kNN grouping of every episode, once (no augmentation, so it never changes), on `device`.
    torch.topk instead of the reference's stable argsort: the same set barring exact ties."""
    centers, local = [], []
    with torch.no_grad():
        for start in range(0, points.shape[0], chunk):
            p = model_lib.normalize_points(points[start:start + chunk].to(device), model.workspace_min,
                                           model.workspace_max)
            batch = torch.arange(p.shape[0], device=device).unsqueeze(1)
            c = p[:, :count]
            d = p.unsqueeze(1) - c.unsqueeze(2)
            d = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
            nearest = torch.topk(d, k, dim=2, largest=False).indices
            centers.append(c)
            local.append((p[batch.unsqueeze(2), nearest] - c.unsqueeze(2)) * model.config["local_scale"])
    return torch.cat(centers), torch.cat(local)


def sample_ddpm(model, schedule, groups, instruction, current, generator):
    """Vanilla DDPM with all T steps from pure noise; returns (E,n,9) and widths."""
    n, e = model.config["horizon"], instruction.shape[0]
    device = instruction.device
    with torch.no_grad():
        context = model.encode_groups(groups[0], groups[1], instruction, current)
        x = torch.randn((e, n, model.config["action_dim"]), generator=generator, device=device)
        for t in reversed(range(schedule.steps)):
            eps, width = model.step(context, x, torch.full((e,), t, dtype=torch.long, device=device))
            x = schedule.step(eps, t, x, generator)
    return x, width


def evaluate(model, schedule, val, val_groups, workspace, count, device):
    g = torch.Generator(device=device).manual_seed(1234)
    sl = slice(0, count)
    groups = ((val_groups[0][0][sl], val_groups[0][1][sl]), (val_groups[1][0][sl], val_groups[1][1][sl]))
    current = data_lib.current_action(val, workspace["min"], workspace["max"])[sl].to(device)
    action, _ = sample_ddpm(model, schedule, groups, val["instruction"][sl].to(device), current, g)
    action = action.cpu()
    subset = {k: v[sl] for k, v in val.items()}
    pos, rot = data_lib.pose_errors(action, subset, workspace["min"], workspace["max"])
    out = {}
    for copies in (1, 2):
        m = subset["copies"] == copies
        if m.any():
            out[f"copies{copies}"] = {
                "median_position_error_m": pos[m].median().item(),
                "median_rotation_error_deg": math.degrees(rot[m].median().item()),
                "success_1cm_10deg": ((pos[m] < 0.01) & (rot[m] < math.radians(10))).float().mean().item(),
                "episodes": int(m.sum())}
    return out


def export(model, ema_state, config, workspace, out_dir, provenance, history):
    os.makedirs(out_dir, exist_ok=True)
    tensors = {k: v.detach().float().cpu().numpy() for k, v in ema_state.items()
               if not k.startswith("workspace_")}
    safetensors_io.write(os.path.join(out_dir, "model.safetensors"), tensors,
                         {"format": "pt", "architecture": config["architecture"]})
    full = {k: v for k, v in config.items() if v is not None}  # an absent key is the default
    full["workspace"] = {"min": workspace["min"], "max": workspace["max"]}
    full["schedule"] = {"num_train_timesteps": 100, "beta_schedule": "squaredcos_cap_v2",
                        "beta_start": 1e-4, "beta_end": 0.02, "variance_type": "fixed_small",
                        "clip_sample": True, "prediction_type": "epsilon"}
    full["training"] = provenance
    with open(os.path.join(out_dir, "config.json"), "w") as f:
        json.dump(full, f, indent=2)
        f.write("\n")
    with open(os.path.join(out_dir, "training_history.json"), "w") as f:
        json.dump(history, f)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        it = [h["iteration"] for h in history["loss"]]
        ax[0].plot(it, [h["loss"] for h in history["loss"]], lw=0.8)
        ax[0].set_yscale("log"); ax[0].set_xlabel("iteration"); ax[0].set_ylabel("training loss (Min-SNR weighted MSE)")
        if history["validation"]:
            vi = [h["iteration"] for h in history["validation"]]
            for key in ("copies1", "copies2"):
                ax[1].plot(vi, [100 * h[key]["median_position_error_m"] for h in history["validation"]],
                           marker="o", label=f"{key}: median position error (cm)")
            ax[1].axhline(3, color="gray", ls="--", lw=0.8)
            ax[1].set_xlabel("iteration"); ax[1].legend(); ax[1].set_title("validation, DDPM 100 steps (EMA)")
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "training_curve.png"), dpi=90)
    except ImportError:
        pass


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", required=True)
    ap.add_argument("--validation", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--train-limit", type=int, default=None)
    ap.add_argument("--batch", type=int, default=32, help="episodes per iteration")
    ap.add_argument("--noise-draws", type=int, default=16, help="noise levels per encoded episode")
    ap.add_argument("--lr", type=float, default=8e-4)
    ap.add_argument("--minutes", type=float, default=45, help="wall-clock training budget")
    ap.add_argument("--max-iterations", type=int, default=100000)
    ap.add_argument("--eval-every", type=int, default=500)
    ap.add_argument("--eval-episodes", type=int, default=256)
    ap.add_argument("--init-from", default=None,
                    help="continue from this exported model (its weights, EMA, curve and provenance)")
    ap.add_argument("--warmup", type=int, default=300, help="learning-rate warm-up iterations")
    ap.add_argument("--min-snr-gamma", type=float, default=5.0, help="loss weighting; inf = plain MSE")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2, help="CPU threads (with --device cpu)")
    ap.add_argument("--device", default="cpu", help="cpu, or cuda on an accelerator (TF32 matrix products there)")
    ap.add_argument("--arch", action="append", default=[], metavar="KEY=INT",
                    help="a from-scratch network's size, e.g. --arch dim=256 --arch step_layers=6 "
                         "(keys: " + ", ".join(SIZE_KEYS) + "); a continued stage keeps its model's")
    ap.add_argument("--step-layers", type=int, default=None,
                    help="with --init-from: grow the step network to this many layers; the new "
                         "layers are appended as identities (their residual projections zero), so "
                         "training starts from exactly the loaded model's predictions")
    ap.add_argument("--gripper-frame-origin", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                    help="the network reads the gripper cloud in the gripper's own frame, placed at this "
                         "world position (model.in_gripper_frame); with --init-from a model that reads it "
                         "as given, training continues from its weights")
    ap.add_argument("--proprioception", action="store_true",
                    help="the network reads the gripper's pose now (added to the instruction token); "
                         "with --init-from a model without it, the new input starts at zero, so "
                         "training starts from exactly the loaded model's predictions")
    args = ap.parse_args()

    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    if device.type == "cuda":
        torch.set_float32_matmul_precision("high")  # TF32 matrix products; the export stays F32
    started = time.time()
    train, workspace = data_lib.load_shards(args.train, args.train_limit)
    val, _ = data_lib.load_shards(args.validation)
    config = model_lib.default_config()
    if args.arch and args.init_from:
        sys.exit("--arch sizes a network trained from scratch; --init-from keeps the loaded one's (see --step-layers)")
    for item in args.arch:
        key, _, value = item.partition("=")
        if key not in SIZE_KEYS or not value.isdigit() or int(value) < 1:
            sys.exit(f"--arch {item}: expected KEY=positive integer, KEY one of {', '.join(SIZE_KEYS)}")
        config[key] = int(value)
    if config["dim"] % config["heads"] != 0:
        sys.exit(f"--arch: dim {config['dim']} must be a multiple of heads {config['heads']}")
    if args.init_from:
        # The architecture is the loaded model's (grown where --step-layers says so).
        with open(os.path.join(args.init_from, "config.json")) as f:
            loaded_config = json.load(f)
        optional = {"proprioception": False, "gripper_frame_origin_m": None}
        config = {k: loaded_config.get(k, optional[k]) if k in optional else loaded_config[k] for k in config}
    gripper_frame_added = args.gripper_frame_origin is not None and config["gripper_frame_origin_m"] is None
    if args.gripper_frame_origin is not None:
        if config["gripper_frame_origin_m"] not in (None, args.gripper_frame_origin):
            sys.exit(f"--gripper-frame-origin: the loaded model reads the gripper at {config['gripper_frame_origin_m']}")
        config["gripper_frame_origin_m"] = list(args.gripper_frame_origin)
    grown_proprioception = args.proprioception and not config["proprioception"]
    if args.proprioception:
        config["proprioception"] = True
    if args.step_layers is not None:
        if not args.init_from or args.step_layers < config["step_layers"]:
            sys.exit("--step-layers grows a loaded model: needs --init-from and at least its step_layers")
        grown_from = config["step_layers"]
        config["step_layers"] = args.step_layers
    model = model_lib.NoisePredictor(config, workspace["min"], workspace["max"]).to(device)
    print(f"parameters: {sum(p.numel() for p in model.parameters())}", flush=True)
    groups = lambda data: (
        precompute_groups(model, data["scene"], config["scene_groups"], config["scene_group_size"], device),
        precompute_groups(model, model.gripper_as_read(data["gripper"], data_lib.current_pose(data)),
                          config["gripper_groups"], config["gripper_group_size"], device))
    train_groups = groups(train)
    val_groups = groups(val)
    print(f"loaded {train['scene'].shape[0]} train / {val['scene'].shape[0]} validation episodes "
          f"and grouped them in {time.time() - started:.0f} s", flush=True)
    train_action = data_lib.target_action(train, workspace["min"], workspace["max"]).to(device)
    train_current = data_lib.current_action(train, workspace["min"], workspace["max"]).to(device)
    train_instruction = train["instruction"].to(device)
    width_target = (train["target_width"] / config["width_scale_m"]).to(device)

    schedule = DdpmSchedule(100, device)
    optimizer = torch.optim.AdamW(model.parameters(), lr=args.lr, betas=(0.95, 0.999), weight_decay=1e-4)
    history = {"loss": [], "validation": []}
    previous = None
    first_iteration = 0
    if args.init_from:
        # Continue a finished run: its exported EMA weights start both the model and the EMA.
        start = model_lib.load(args.init_from)
        grown = args.step_layers is not None or grown_proprioception
        missing, unexpected = model.load_state_dict({k: v.to(device) for k, v in start.state_dict().items()},
                                                    strict=not grown)
        if grown:
            new_tensors = tuple(f"step_layers.{i}." for i in range(grown_from, args.step_layers)) \
                if args.step_layers is not None else ()
            new_tensors += ("proprio_token.",) if grown_proprioception else ()
            if unexpected or not all(k.startswith(new_tensors) for k in missing):
                sys.exit(f"the loaded weights do not fit the grown network "
                         f"(missing {missing[:3]}, unexpected {unexpected[:3]})")
        if args.step_layers is not None:
            model_lib.zero_new_step_layers(model, grown_from)
            print(f"grew the step network from {grown_from} to {args.step_layers} layers "
                  f"({len(missing)} new tensors)", flush=True)
        if grown_proprioception:
            model_lib.zero_proprioception(model)
            print("added the gripper's pose as an input, at zero", flush=True)
        previous = loaded_config["training"]
        with open(os.path.join(args.init_from, "training_history.json")) as f:
            history = json.load(f)
        first_iteration = previous["iterations"] + previous.get("first_iteration", 0)
    ema = {k: v.detach().clone() for k, v in model.state_dict().items()}
    budget_s = args.minutes * 60
    episodes = train["scene"].shape[0]
    warmup = args.warmup
    train_started = time.time()
    iteration = 0
    running = None
    while iteration < args.max_iterations and time.time() - train_started < budget_s:
        # Cosine learning rate over the time budget (the iteration count is not known up front).
        progress = min(1.0, (time.time() - train_started) / budget_s)
        lr = args.lr * min(1.0, (iteration + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * progress))
        for group in optimizer.param_groups:
            group["lr"] = lr
        idx = torch.randint(0, episodes, (args.batch,), device=device)
        context = model.encode_groups((train_groups[0][0][idx], train_groups[0][1][idx]),
                                      (train_groups[1][0][idx], train_groups[1][1][idx]),
                                      train_instruction[idx], train_current[idx])
        draws = args.noise_draws
        x0 = train_action[idx].unsqueeze(1).expand(-1, draws, -1, -1)  # (B,D,n,9)
        noise = torch.randn_like(x0)
        t = torch.randint(0, schedule.steps, (args.batch, draws), device=device)
        x_t = schedule.add_noise(x0.reshape(-1, *x0.shape[2:]), noise.reshape(-1, *x0.shape[2:]),
                                 t.reshape(-1)).view_as(x0)
        eps, width = model.step_draws(context, x_t, t)
        # Min-SNR-gamma weighting (Hang et al. 2023) of the epsilon loss: min(SNR, gamma)/SNR.
        # At small t the epsilon target hinges on millimetres of x0 and its gradients drown
        # the mid-t signal that decides which object is the target; unweighted, three runs
        # sat at the prior's loss for 1000+ iterations.
        abar = schedule.abar_on_device[t].float()
        snr = abar / (1 - abar)
        weight = torch.clamp(snr, max=args.min_snr_gamma) / snr
        loss_eps = (weight.unsqueeze(-1).unsqueeze(-1) * (eps - noise) ** 2).mean()
        loss_width = F.mse_loss(width[..., 0], width_target[idx].unsqueeze(1).expand(-1, draws))
        loss = loss_eps + loss_width
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimizer.step()
        decay = min(0.999, (1 + iteration) / (10 + iteration)) if previous is None else 0.999
        with torch.no_grad():
            for k, v in model.state_dict().items():
                if v.dtype.is_floating_point:
                    ema[k].mul_(decay).add_(v.detach(), alpha=1 - decay)
        iteration += 1
        running = loss.item() if running is None else 0.98 * running + 0.02 * loss.item()
        if iteration % 25 == 0:
            history["loss"].append({"iteration": first_iteration + iteration, "loss": running,
                                    "eps": loss_eps.item(), "width": loss_width.item()})
        if iteration % 100 == 0:
            el = time.time() - train_started
            print(f"it {iteration} loss {running:.4f} lr {lr:.2e} {el / iteration:.2f} s/it "
                  f"elapsed {el / 60:.1f} min", flush=True)
        if iteration % args.eval_every == 0:
            current = {k: v.clone() for k, v in model.state_dict().items()}
            model.load_state_dict(ema)
            metrics = evaluate(model, schedule, val, val_groups, workspace, args.eval_episodes, device)
            model.load_state_dict(current)
            metrics["iteration"] = first_iteration + iteration
            history["validation"].append(metrics)
            print("validation", json.dumps(metrics), flush=True)

    model.load_state_dict(ema)
    final = evaluate(model, schedule, val, val_groups, workspace, val["scene"].shape[0], device)
    final["iteration"] = first_iteration + iteration
    history["validation"].append(final)
    print("final validation", json.dumps(final), flush=True)
    provenance = {
        "command": " ".join(["/usr/bin/python3"] + sys.argv),
        "seed": args.seed, "train_episodes": int(episodes),
        "validation_episodes": int(val["scene"].shape[0]), "iterations": iteration,
        "batch_episodes": args.batch, "noise_draws": args.noise_draws, "lr": args.lr,
        "min_snr_gamma": args.min_snr_gamma,
        **({"step_layers_grown_from": grown_from} if args.step_layers is not None else {}),
        **({"proprioception_added": True} if grown_proprioception else {}),
        **({"gripper_frame_added": True} if gripper_frame_added else {}),
        "minutes": round((time.time() - started) / 60, 1), "torch": torch.__version__,
        "device": torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu",
        "final_validation": final}
    if previous is not None:
        provenance["first_iteration"] = first_iteration
        provenance["continued_from"] = previous
    export(model, ema, config, workspace, args.out, provenance, history)
    print(f"exported to {args.out}", flush=True)


if __name__ == "__main__":
    main()
