# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The connector (paper section 3.1): a bidirectional transformer over all query outputs.

[H_a | H_i | Qt_f | Qt_c] (B, N, D) from the backbone -> (with input_norm 'running':
standardised per position and feature) -> projected to the connector width, a learned
embedding per query set, full (non-causal) self-attention -> split back per set. The heads read
the action and hindsight parts; the memory parts let what was remembered reach them.
"""
from __future__ import annotations

import torch
from torch import nn

from remem_vla_ros.model.config import ConnectorConfig


class RunningStandardizer(nn.Module):
    """x -> (x - mean) / std per element of the trailing ``shape``, with mean and variance
    running averages over training batches (buffers: saved in the checkpoint, not trained).

    Unlike BatchNorm it normalises by the running statistics in training too, so a training
    batch (8 streaming slots, some at the same instant of the same kind of episode) is
    scaled exactly as a single closed-loop tick is. The first training batch sets the
    statistics; each later one moves them by ``momentum``. No gradient flows through them.
    """

    def __init__(self, shape: tuple[int, ...], momentum: float = 0.01, eps: float = 1e-8
                 ) -> None:
        super().__init__()
        self.momentum, self.eps = momentum, eps
        self.register_buffer('mean', torch.zeros(shape))
        self.register_buffer('var', torch.ones(shape))
        self.register_buffer('batches', torch.zeros((), dtype=torch.long))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training:
            with torch.no_grad():
                flat = x.detach().reshape(-1, *self.mean.shape)
                mean, var = flat.mean(0), flat.var(0, unbiased=False)
                rate = 1.0 if int(self.batches) == 0 else self.momentum
                # The variance about the running mean: a drift of the mean counts as spread.
                var = var + (mean - self.mean).square() * (1 - rate)
                self.mean.lerp_(mean, rate)
                self.var.lerp_(var, rate)
                self.batches += 1
        return (x - self.mean) / (self.var + self.eps).sqrt()


class Connector(nn.Module):

    def __init__(self, config: ConnectorConfig, in_width: int, group_sizes: tuple[int, ...]
                 ) -> None:
        super().__init__()
        self.group_sizes = group_sizes
        W = config.width
        self.standardize = (RunningStandardizer((sum(group_sizes), in_width))
                            if config.input_norm == 'running' else nn.Identity())
        self.proj = nn.Linear(in_width, W)
        # Which query set each position belongs to; the sets are otherwise indistinguishable.
        self.group_embed = nn.Parameter(torch.randn(len(group_sizes), W) * 0.02)
        layer = nn.TransformerEncoderLayer(W, config.heads, 4 * W, dropout=0.0,
                                           activation='gelu', batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, config.layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(W)
        self.register_buffer('group_index', torch.repeat_interleave(
            torch.arange(len(group_sizes)), torch.tensor(group_sizes)), persistent=False)

    def forward(self, hidden: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """(B, N, D) -> one (B, N_g, W) tensor per query set, in the order of ``group_sizes``."""
        x = self.proj(self.standardize(hidden)) + self.group_embed[self.group_index]
        x = self.norm(self.encoder(x))
        return tuple(x.split(self.group_sizes, dim=1))
