"""DDPM schedule and sampler of Diffusion Policy (ALGORITHMS.md §4.1): T = 100,
squaredcos_cap_v2, fixed_small variance, x0 clipped to [-1, 1], epsilon prediction."""
import math

import torch


def squaredcos_cap_v2_betas(steps, max_beta=0.999):
    abar = lambda s: math.cos((s + 0.008) / 1.008 * math.pi / 2) ** 2
    return torch.tensor([min(1 - abar((i + 1) / steps) / abar(i / steps), max_beta) for i in range(steps)],
                        dtype=torch.float64)


class DdpmSchedule:
    def __init__(self, steps=100, device="cpu"):
        self.steps = steps
        self.betas = squaredcos_cap_v2_betas(steps)
        self.alphas = 1 - self.betas
        self.abar = torch.cumprod(self.alphas, 0)  # on the CPU: step() reads scalars of it
        # The training loop indexes abar by timesteps on the device: a copy kept there.
        self.abar_on_device = self.abar.to(device)

    def add_noise(self, x0, noise, t):
        a = self.abar_on_device[t].float().view(-1, *([1] * (x0.dim() - 1)))
        return a.sqrt() * x0 + (1 - a).sqrt() * noise

    def step(self, eps, t, x, generator=None):
        """One reverse step at integer t (same for the batch) with the full chain."""
        abar_t = self.abar[t].item()
        abar_prev = self.abar[t - 1].item() if t > 0 else 1.0
        beta_t = self.betas[t].item()
        x0 = ((x - math.sqrt(1 - abar_t) * eps) / math.sqrt(abar_t)).clamp(-1, 1)
        mean = (math.sqrt(abar_prev) * beta_t / (1 - abar_t)) * x0 + \
               (math.sqrt(1 - beta_t) * (1 - abar_prev) / (1 - abar_t)) * x
        if t == 0:
            return mean
        var = max((1 - abar_prev) / (1 - abar_t) * beta_t, 1e-20)
        return mean + math.sqrt(var) * torch.randn(x.shape, generator=generator, device=x.device)
