# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""DDPM noise schedule (training) and DDIM sampling (inference) for action chunks.

Epsilon prediction, ``squaredcos_cap_v2`` betas (Nichol & Dhariwal), DDIM with eta = 0, the
"leading" timestep spacing, the final step to alpha = 1 and x0 clipped to [-1, 1]: the settings
diffusion policies use with diffusers, written out in torch so nothing else is needed.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import torch


def betas_for(schedule: str, steps: int) -> torch.Tensor:
    if schedule == 'linear':
        return torch.linspace(1e-4, 0.02, steps, dtype=torch.float64)

    def alpha_bar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    return torch.tensor([min(1 - alpha_bar((i + 1) / steps) / alpha_bar(i / steps), 0.999)
                         for i in range(steps)], dtype=torch.float64)


class NoiseSchedule:
    """alphas_cumprod of the DDPM forward process, and the DDIM reverse process over it."""

    def __init__(self, schedule: str, train_steps: int) -> None:
        betas = betas_for(schedule, train_steps)
        self.train_steps = train_steps
        self.alphas_cumprod = torch.cumprod(1.0 - betas, 0).float()      # (T,)

    def add_noise(self, x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """x_t = sqrt(a_t) x0 + sqrt(1 - a_t) eps, t (B,) long."""
        a = self.alphas_cumprod.to(x0.device)[t].view(-1, *([1] * (x0.dim() - 1)))
        return a.sqrt() * x0 + (1 - a).sqrt() * noise

    def ddim_timesteps(self, steps: int) -> list[int]:
        stride = self.train_steps // steps
        return [i * stride for i in reversed(range(steps))]

    def sample(self, predict_noise: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
               shape: tuple[int, ...], steps: int, generator: torch.Generator | None,
               device: torch.device) -> torch.Tensor:
        """DDIM (eta = 0) from Gaussian noise; deterministic given the generator."""
        x = torch.randn(shape, generator=generator, device=device)
        ac = self.alphas_cumprod.to(device)
        stride = self.train_steps // steps
        for t in self.ddim_timesteps(steps):
            eps = predict_noise(x, torch.full((shape[0],), t, dtype=torch.long, device=device))
            a_t = ac[t]
            a_prev = ac[t - stride] if t - stride >= 0 else torch.ones((), device=device)
            x0 = ((x - (1 - a_t).sqrt() * eps) / a_t.sqrt()).clamp(-1, 1)
            eps = (x - a_t.sqrt() * x0) / (1 - a_t).sqrt()    # consistent with the clipped x0
            x = a_prev.sqrt() * x0 + (1 - a_prev).sqrt() * eps
        return x
