# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Min-max normalisation of actions and states to [-1, 1], with stats saved in the checkpoint.

Stats come from the dataset (data/ computes them); a dimension that never moves (max == min, e.g.
a gripper never closed in the demos) maps to 0 and back to its constant, never a division by 0.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

EPS = 1e-6


class RangeNormalizer(nn.Module):
    """x in [min, max] <-> [-1, 1] per dimension; min/max are buffers (saved, not trained).

    ``dim`` is the trailing shape the stats cover: an int (one range per feature) or a tuple,
    e.g. (K, A) for one range per chunk step and feature (relative actions: step 0 moves
    millimetres, step 29 decimetres, and each gets the whole [-1, 1]).
    """

    def __init__(self, dim: int | tuple[int, ...], low: Sequence | None = None,
                 high: Sequence | None = None) -> None:
        super().__init__()
        shape = (dim,) if isinstance(dim, int) else tuple(dim)
        low = torch.full(shape, -1.0) if low is None else torch.tensor(low, dtype=torch.float32)
        high = torch.full(shape, 1.0) if high is None else torch.tensor(high,
                                                                         dtype=torch.float32)
        if low.shape != shape or high.shape != shape or bool((high < low).any()):
            raise ValueError(f'normalisation stats must have shape {shape} with max >= min, '
                             f'got min={low.tolist()} max={high.tolist()}')
        self.register_buffer('low', low)
        self.register_buffer('high', high)

    def _center_half(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        half = (self.high - self.low) / 2
        moves = half > EPS
        return (self.high + self.low) / 2, torch.where(moves, half, torch.ones_like(half)), moves

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        center, half, moves = self._center_half()
        return torch.where(moves, (x - center) / half, torch.zeros_like(x))

    def unnormalize(self, x: torch.Tensor) -> torch.Tensor:
        center, half, moves = self._center_half()
        return torch.where(moves, x * half + center, center.expand_as(x))

    def stats(self) -> dict[str, list[float]]:
        return {'min': self.low.tolist(), 'max': self.high.tolist()}
