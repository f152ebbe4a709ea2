# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The connector (paper section 3.1): a bidirectional transformer over all query outputs.

[H_a | H_i | Qt_f | Qt_c] (B, N, D) from the backbone -> projected to the connector width, a
learned embedding per query set, full (non-causal) self-attention -> split back per set. The
heads read the action and hindsight parts; the memory parts let what was remembered reach them.
"""
from __future__ import annotations

import torch
from torch import nn

from remem_vla_ros.model.config import ConnectorConfig


class Connector(nn.Module):

    def __init__(self, config: ConnectorConfig, in_width: int, group_sizes: tuple[int, ...]
                 ) -> None:
        super().__init__()
        self.group_sizes = group_sizes
        W = config.width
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
        x = self.proj(hidden) + self.group_embed[self.group_index]        # (B, N, W)
        x = self.norm(self.encoder(x))
        return tuple(x.split(self.group_sizes, dim=1))
