# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The two heads on the connector's features (paper section 3.1 and 3.2.1).

- ActionHead: a transformer denoiser over the K noisy action steps that cross-attends to the
  action-query features (and a proprioception token when enabled); trained as an epsilon-
  prediction DDPM, sampled with DDIM (diffusion.py). Actions live in [-1, 1] here.
- PastImageHead: Past Observation Prediction. A ViT-style patch decoder: one learned query per
  output patch cross-attends to the hindsight features, each becomes p x p x 3 pixels.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from remem_vla_ros.model.config import ActionHeadConfig, ImageHeadConfig
from remem_vla_ros.model.diffusion import NoiseSchedule
from remem_vla_ros.model.embeddings import sinusoid


def _decoder(width: int, heads: int, layers: int) -> nn.TransformerDecoder:
    layer = nn.TransformerDecoderLayer(width, heads, 4 * width, dropout=0.0, activation='gelu',
                                       batch_first=True, norm_first=True)
    return nn.TransformerDecoder(layer, layers)


class ActionHead(nn.Module):

    def __init__(self, config: ActionHeadConfig, action_dim: int, cond_width: int,
                 state_dim: int | None) -> None:
        super().__init__()
        self.config = config
        self.action_dim = action_dim
        W = config.width
        self.schedule = NoiseSchedule(config.schedule, config.train_steps)
        self.action_in = nn.Linear(action_dim, W)
        self.step_pos = nn.Parameter(torch.randn(config.chunk_size, W) * 0.02)
        self.time_mlp = nn.Sequential(nn.Linear(W, W), nn.SiLU(), nn.Linear(W, W))
        self.cond_in = nn.Linear(cond_width, W)
        self.state_in = nn.Linear(state_dim, W) if state_dim else None
        self.decoder = _decoder(W, config.heads, config.layers)
        self.norm = nn.LayerNorm(W)
        self.out = nn.Linear(W, action_dim)

    def condition(self, action_features: torch.Tensor, state: torch.Tensor | None
                  ) -> torch.Tensor:
        """(B, N_a, W_c) [+ state (B, S) in [-1, 1]] -> cross-attention memory (B, M, W)."""
        cond = self.cond_in(action_features)
        if self.state_in is not None:
            cond = torch.cat([cond, self.state_in(state)[:, None]], 1)
        return cond

    def predict_noise(self, noisy: torch.Tensor, t: torch.Tensor, cond: torch.Tensor
                      ) -> torch.Tensor:
        """noisy (B, K, A), t (B,) -> predicted epsilon, or x0 for prediction 'sample'."""
        x = self.action_in(noisy) + self.step_pos
        x = x + self.time_mlp(sinusoid(t, x.shape[-1]))[:, None]
        return self.out(self.norm(self.decoder(x, cond)))

    def loss(self, actions: torch.Tensor, mask: torch.Tensor, cond: torch.Tensor,
             sample_weight: torch.Tensor | None = None) -> torch.Tensor:
        """DDPM loss; actions (B, K, A) in [-1, 1]; mask (B, K) marks real (not padded) steps;
        ``sample_weight`` (B,) weights each sample (None: 1). The weighted mean over real steps,
        averaged over ``noise_samples`` (timestep, noise) draws per sample."""
        weight = mask.float()
        if sample_weight is not None:
            weight = weight * sample_weight.float()[:, None]
        n = self.config.noise_samples
        if n > 1:
            actions, weight, cond = (x.repeat_interleave(n, 0) for x in (actions, weight, cond))
        B = actions.shape[0]
        noise = torch.randn_like(actions)
        t = torch.randint(0, self.schedule.train_steps, (B,), device=actions.device)
        target = actions if self.config.prediction == 'sample' else noise
        error = (self.predict_noise(self.schedule.add_noise(actions, noise, t), t, cond)
                 - target).square().mean(-1)                                      # (B, K)
        return (error * weight).sum() / weight.sum().clamp(min=1.0)

    def sample(self, cond: torch.Tensor, generator: torch.Generator | None = None,
               steps: int | None = None) -> torch.Tensor:
        """A chunk (B, K, A) in [-1, 1] by DDIM."""
        shape = (cond.shape[0], self.config.chunk_size, self.action_dim)
        alphas = self.schedule.alphas_cumprod.to(cond.device)

        def noise(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            out = self.predict_noise(x, t, cond)
            if self.config.prediction == 'epsilon':
                return out
            a = alphas[t].view(-1, 1, 1)            # the noise the predicted x0 implies
            return (x - a.sqrt() * out.clamp(-1, 1)) / (1 - a).sqrt()
        return self.schedule.sample(noise, shape, steps or self.config.sample_steps, generator,
                                    cond.device)


class PastImageHead(nn.Module):

    def __init__(self, config: ImageHeadConfig, cond_width: int) -> None:
        super().__init__()
        self.config = config
        W, p = config.width, config.patch_size
        self.grid = config.image_size // p
        self.patch_queries = nn.Parameter(torch.randn(self.grid * self.grid, W) * 0.02)
        self.cond_in = nn.Linear(cond_width, W)
        self.decoder = _decoder(W, config.heads, config.layers)
        self.norm = nn.LayerNorm(W)
        self.to_pixels = nn.Linear(W, p * p * 3)

    def forward(self, hindsight: torch.Tensor) -> torch.Tensor:
        """(B, N_i, W_c) -> reconstruction (B, S, S, 3) in [-1, 1] pixel units."""
        B = hindsight.shape[0]
        x = self.decoder(self.patch_queries.expand(B, -1, -1), self.cond_in(hindsight))
        patches = self.to_pixels(self.norm(x))                               # (B, G*G, p*p*3)
        g, p = self.grid, self.config.patch_size
        return patches.view(B, g, g, p, p, 3).permute(0, 1, 3, 2, 4, 5).reshape(B, g * p,
                                                                                 g * p, 3)

    def target(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, H, W, 3) uint8 -> (B, S, S, 3) float in [-1, 1], area-resized."""
        return to_unit_range(resize(frames, self.config.image_size))

    def loss(self, hindsight: torch.Tensor, frames: torch.Tensor, mask: torch.Tensor
             ) -> torch.Tensor:
        """MSE to the past frame, over the samples where ``mask`` (B,) is true."""
        error = (self(hindsight) - self.target(frames)).square().mean((1, 2, 3))
        weight = mask.float()
        return (error * weight).sum() / weight.sum().clamp(min=1.0)


def to_unit_range(images: torch.Tensor) -> torch.Tensor:
    return images.float() / 127.5 - 1.0


def resize(images: torch.Tensor, size: int) -> torch.Tensor:
    """(..., H, W, 3) uint8 -> (..., size, size, 3) uint8; area averaging when shrinking."""
    H, W = images.shape[-3:-1]
    if H == size and W == size:
        return images
    lead = images.shape[:-3]
    x = images.reshape(-1, H, W, 3).permute(0, 3, 1, 2).float()
    mode = 'area' if size <= min(H, W) else 'bilinear'
    x = F.interpolate(x, size=(size, size), mode=mode,
                      **({} if mode == 'area' else {'align_corners': False}))
    x = x.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1)
    return x.reshape(*lead, size, size, 3)
