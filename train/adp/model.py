"""The reference noise predictor: 3D Diffuser Actor in small (DESIGN.md §5).

encode(scene, gripper, instruction[, current]) runs once per request and returns the
context (`current`: the gripper's pose now, as an action, for models with proprioception);
step(context, a_t, t) runs once per denoising step. Both are batched over requests. Every
operation here has an exact counterpart in core/src/predictor (the parity test holds them
to 1e-4), so keep the two in step: same op order, same constants.

Shapes: B batch, N points, G groups, k group size, C width, T_c context tokens,
n horizon, 9 = action (normalized position 3 + 6-D rotation).
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

LN_EPS = 1e-5


def default_config():
    return {
        "architecture": "adp-reference-v1",
        "scene_points": 1024, "gripper_points": 256,
        "scene_groups": 32, "scene_group_size": 128, "gripper_groups": 8, "gripper_group_size": 64, "local_scale": 10.0,
        "dim": 128, "heads": 4, "ffn_dim": 256, "context_layers": 2, "step_layers": 3,
        "point_hidden": 32, "point_dim": 64, "instruction_dim": 512, "horizon": 1, "action_dim": 9,
        "width_scale_m": 0.2, "proprioception": False,
        # None: the gripper cloud is read as given (world frame). [x, y, z]: it is first moved
        # so that the gripper's pose when it was taken becomes this position with the world's
        # axes (in_gripper_frame), so that the tokens see the held object against fingers that
        # never move. encode then needs that pose.
        "gripper_frame_origin_m": None,
    }


def normalize_points(points, lo, hi):
    """World meters -> the workspace's [-1, 1] box (not clamped: observations may lie outside)."""
    return 2.0 * (points - lo) / (hi - lo) - 1.0


def in_gripper_frame(points, position, rotation, origin):
    """World points (B,N,3) -> the gripper's frame (world_R_gripper `rotation` (B,3,3), its
    position (B,3)), moved to `origin` (3,): R^T (p - t) + origin (core: the encode's
    TransformedCloud; the same to float rounding)."""
    return torch.matmul(points - position.unsqueeze(1), rotation) + torch.as_tensor(origin, dtype=points.dtype)


def group_points(points, centers_idx, k):
    """k nearest points of each center (ties to the lower index). Returns centers (B,G,3) and
    neighbours (B,G,k,3)."""
    b = points.shape[0]
    batch = torch.arange(b, device=points.device).unsqueeze(1)
    centers = points[batch, centers_idx]
    d = points.unsqueeze(1) - centers.unsqueeze(2)  # (B,G,N,3)
    d = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
    nearest = torch.argsort(d, dim=2, stable=True)[:, :, :k]
    neighbours = points[batch.unsqueeze(2), nearest]
    return centers, neighbours


def sinusoidal_embedding(t, dim):
    """Diffusion Policy's SinusoidalPosEmb: [sin(t f_i), cos(t f_i)], f_i = 10000^(-i/(half-1))."""
    half = dim // 2
    freq = torch.exp(torch.arange(half, dtype=torch.float32, device=t.device) * (-math.log(10000.0) / (half - 1)))
    angle = t.float().unsqueeze(1) * freq.unsqueeze(0)
    return torch.cat([torch.sin(angle), torch.cos(angle)], dim=1)


class Attention(nn.Module):
    """Multi-head attention with separate q, k, v, o projections (bias everywhere)."""

    def __init__(self, dim, heads):
        super().__init__()
        self.heads = heads
        self.q = nn.Linear(dim, dim)
        self.k = nn.Linear(dim, dim)
        self.v = nn.Linear(dim, dim)
        self.o = nn.Linear(dim, dim)

    def attend(self, q, k, v):
        b, tq, c = q.shape
        h = self.heads
        q = q.view(b, tq, h, c // h).transpose(1, 2)
        k = k.view(b, k.shape[1], h, c // h).transpose(1, 2)
        v = v.view(b, v.shape[1], h, c // h).transpose(1, 2)
        w = torch.softmax(q @ k.transpose(2, 3) / math.sqrt(c // h), dim=-1)
        return self.o((w @ v).transpose(1, 2).reshape(b, tq, c))


class ContextLayer(nn.Module):
    """Pre-LN transformer layer over the context tokens."""

    def __init__(self, dim, heads, ffn_dim):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=LN_EPS)
        self.attn = Attention(dim, heads)
        self.norm2 = nn.LayerNorm(dim, eps=LN_EPS)
        self.ffn1 = nn.Linear(dim, ffn_dim)
        self.ffn2 = nn.Linear(ffn_dim, dim)

    def forward(self, x):
        y = self.norm1(x)
        x = x + self.attn.attend(self.attn.q(y), self.attn.k(y), self.attn.v(y))
        return x + self.ffn2(F.gelu(self.ffn1(self.norm2(x))))


class StepLayer(nn.Module):
    """Action tokens attend to [context ; action tokens], with adaptive LayerNorm conditioning
    (shift/scale from the timestep + instruction). The context's keys and values depend only
    on the observation, so encode() computes them once per request."""

    def __init__(self, dim, heads, ffn_dim):
        super().__init__()
        self.modulation = nn.Linear(dim, 4 * dim)
        self.attn = Attention(dim, heads)
        self.ffn1 = nn.Linear(dim, ffn_dim)
        self.ffn2 = nn.Linear(ffn_dim, dim)

    def forward(self, h, cond_act, context_k, context_v):
        """h (B,D,n,C): D independent draws (noise levels) of the same request's n action
        tokens; cond_act (B,D,C); context_k/v (B,T_c,C). Each draw's tokens attend to the
        request's context and to that draw's own tokens only (D = 1 at inference)."""
        b, d, n, c = h.shape
        heads = self.attn.heads
        dh = c // heads
        shift1, scale1, shift2, scale2 = self.modulation(cond_act).unsqueeze(2).split(c, dim=-1)
        x = F.layer_norm(h, (c,), eps=LN_EPS) * (1 + scale1) + shift1
        q = self.attn.q(x).view(b, d, n, heads, dh)
        k_self = self.attn.k(x).view(b, d, n, heads, dh)
        v_self = self.attn.v(x).view(b, d, n, heads, dh)
        kc = context_k.view(b, -1, heads, dh)
        vc = context_v.view(b, -1, heads, dh)
        scale = 1.0 / math.sqrt(dh)
        logits_ctx = torch.einsum("bdnhe,bthe->bdnht", q, kc) * scale
        logits_self = torch.einsum("bdnhe,bdmhe->bdnhm", q, k_self) * scale
        w = torch.softmax(torch.cat([logits_ctx, logits_self], dim=-1), dim=-1)
        t_c = kc.shape[1]
        attended = torch.einsum("bdnht,bthe->bdnhe", w[..., :t_c], vc) + \
            torch.einsum("bdnhm,bdmhe->bdnhe", w[..., t_c:], v_self)
        h = h + self.attn.o(attended.reshape(b, d, n, c))
        x = F.layer_norm(h, (c,), eps=LN_EPS) * (1 + scale2) + shift2
        return h + self.ffn2(F.gelu(self.ffn1(x)))


class NoisePredictor(nn.Module):
    def __init__(self, config, workspace_min, workspace_max):
        super().__init__()
        self.config = dict(config)
        c = config["dim"]
        self.register_buffer("workspace_min", torch.tensor(workspace_min, dtype=torch.float32))
        self.register_buffer("workspace_max", torch.tensor(workspace_max, dtype=torch.float32))
        self.point1 = nn.Linear(3, config["point_hidden"])
        self.point2 = nn.Linear(config["point_hidden"], config["point_dim"])
        self.point3 = nn.Linear(config["point_dim"], c)
        self.center1 = nn.Linear(3, c)
        self.center2 = nn.Linear(c, c)
        self.token_type = nn.Parameter(torch.randn(3, c) * 0.02)  # scene, gripper, instruction
        self.instruction_token = nn.Linear(config["instruction_dim"], c)
        if config.get("proprioception", False):
            # The gripper's pose now, encoded as an action, added to the instruction token.
            self.proprio_token = nn.Linear(config["action_dim"], c)
        self.context_layers = nn.ModuleList(
            [ContextLayer(c, config["heads"], config["ffn_dim"]) for _ in range(config["context_layers"])])
        self.context_norm = nn.LayerNorm(c, eps=LN_EPS)
        self.instruction_cond = nn.Linear(config["instruction_dim"], c)
        self.time1 = nn.Linear(c, c)
        self.time2 = nn.Linear(c, c)
        self.action_in = nn.Linear(config["action_dim"], c)
        self.action_index = nn.Parameter(torch.randn(config["horizon"], c) * 0.02)
        self.step_layers = nn.ModuleList(
            [StepLayer(c, config["heads"], config["ffn_dim"]) for _ in range(config["step_layers"])])
        self.out_norm = nn.LayerNorm(c, eps=LN_EPS)
        self.eps_head = nn.Linear(c, config["action_dim"])
        self.width_head = nn.Linear(c, 1)

    # ---- encode -----------------------------------------------------------------------
    def groups(self, points, count, size):
        """World points (B,N,3) -> normalized group centers (B,G,3) and scaled local offsets
        (B,G,k,3). The centers are the first G points: the input is a seeded random
        subsample, so they are a random, density-weighted choice that lands on the objects
        (farthest point sampling spread them over the empty table instead). Groups are large
        (128 of 1024 scene points: about half an object) so that a token sees enough of a
        shape to tell it from the others. Depends only on the observation; training
        precomputes it once."""
        cfg = self.config
        p = normalize_points(points, self.workspace_min, self.workspace_max)
        centers_idx = torch.arange(count, device=p.device).unsqueeze(0).expand(p.shape[0], -1)
        centers, neighbours = group_points(p, centers_idx, size)
        return centers, (neighbours - centers.unsqueeze(2)) * cfg["local_scale"]

    def gripper_as_read(self, gripper, gripper_pose=None):
        """The gripper cloud (B,N,3) as the network reads it: as given, or in the gripper's
        frame (gripper_pose: data.current_pose) when the config has gripper_frame_origin_m."""
        origin = self.config.get("gripper_frame_origin_m")
        if origin is None:
            return gripper
        if gripper_pose is None:
            raise ValueError("this model reads the gripper cloud in the gripper's frame: pass gripper_pose")
        return in_gripper_frame(gripper, *gripper_pose, origin)

    def group_tokens(self, centers, local, type_index):
        # PointNet: per-point MLP, max over the group, then a projection to the token width.
        feature = self.point3(self.point2(F.relu(self.point1(local))).amax(dim=2))
        position = self.center2(F.relu(self.center1(centers)))
        return feature + position + self.token_type[type_index]

    def encode(self, scene, gripper, instruction, current=None, gripper_pose=None):
        """scene (B,Ns,3), gripper (B,Ng,3) world meters; instruction (B,512); current (B,9):
        the gripper's pose now as a normalized action (data.current_action), read only by a
        model with proprioception; gripper_pose: (position (B,3), world_R_gripper (B,3,3)),
        data.current_pose, read only by a model with gripper_frame_origin_m.
        Returns dict: tokens (B,T_c,C) after the final norm, instruction_cond (B,C), and the
        per-step-layer keys/values."""
        cfg = self.config
        return self.encode_groups(self.groups(scene, cfg["scene_groups"], cfg["scene_group_size"]),
                                  self.groups(self.gripper_as_read(gripper, gripper_pose), cfg["gripper_groups"],
                                              cfg["gripper_group_size"]), instruction,
                                  current)

    def encode_groups(self, scene_groups, gripper_groups, instruction, current=None):
        instruction_token = self.instruction_token(instruction) + self.token_type[2]
        if self.config.get("proprioception", False):
            if current is None:
                raise ValueError("this model reads the gripper's pose (proprioception): pass current")
            instruction_token = instruction_token + self.proprio_token(current)
        x = torch.cat([
            self.group_tokens(*scene_groups, 0),
            self.group_tokens(*gripper_groups, 1),
            instruction_token.unsqueeze(1)], dim=1)
        for layer in self.context_layers:
            x = layer(x)
        tokens = self.context_norm(x)
        return {"tokens": tokens, "instruction_cond": self.instruction_cond(instruction),
                "keys": [layer.attn.k(tokens) for layer in self.step_layers],
                "values": [layer.attn.v(tokens) for layer in self.step_layers]}

    # ---- step -------------------------------------------------------------------------
    def step(self, context, a_t, t):
        """a_t (B,n,9) normalized action, t (B,) integer timesteps.
        Returns eps (B,n,9) and the gripper width (B,n) in width_scale_m units."""
        eps, width = self.step_draws(context, a_t.unsqueeze(1), t.unsqueeze(1))
        return eps[:, 0], width[:, 0]

    def step_draws(self, context, a_t, t):
        """Training form: a_t (B,D,n,9), t (B,D): D noise draws per encoded request."""
        b, d = t.shape
        c = self.config["dim"]
        temb = sinusoidal_embedding(t.reshape(-1), c).view(b, d, c)
        cond = self.time2(F.silu(self.time1(temb))) + context["instruction_cond"].unsqueeze(1)
        cond_act = F.silu(cond)
        h = self.action_in(a_t) + self.action_index
        for layer, k, v in zip(self.step_layers, context["keys"], context["values"]):
            h = layer(h, cond_act, k, v)
        out = self.out_norm(h)
        return self.eps_head(out), self.width_head(out).squeeze(-1)


def zero_new_step_layers(model, first_new):
    """Step layers from first_new on become identities: their attention output and second FFN
    projections are zero, so the residual stream passes through them unchanged until training
    moves those projections (the rest of each new layer keeps its random initialization, which
    is what lets the gradient reach it)."""
    with torch.no_grad():
        for layer in model.step_layers[first_new:]:
            for linear in (layer.attn.o, layer.ffn2):
                linear.weight.zero_()
                linear.bias.zero_()


def zero_proprioception(model):
    """The gripper's-pose input of a model grown from one without it starts at zero, so the
    grown model first predicts exactly what the loaded one does (the weights' gradient is
    the pose times the instruction token's, so training moves them)."""
    with torch.no_grad():
        model.proprio_token.weight.zero_()
        model.proprio_token.bias.zero_()


def load(model_dir):
    """A NoisePredictor from <model_dir>/{config.json, model.safetensors}."""
    import json
    import os

    from . import safetensors_io
    with open(os.path.join(model_dir, "config.json")) as f:
        config = json.load(f)
    model = NoisePredictor(config, config["workspace"]["min"], config["workspace"]["max"])
    tensors, _ = safetensors_io.read(os.path.join(model_dir, "model.safetensors"))
    state = {k: torch.from_numpy(v) for k, v in tensors.items()}
    state["workspace_min"] = model.workspace_min
    state["workspace_max"] = model.workspace_max
    model.load_state_dict(state)
    model.eval()
    return model
