# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Min-max normalisation of actions and states to [-1, 1], with stats saved in the checkpoint.

Stats come from the dataset (data/ computes them); a dimension that does not move (a gripper
never closed in the demos, a joint the demos hold still) maps to 0 and back to its constant,
never a division by 0.

"Does not move" is a half-range up to STILL_HALF_RANGE, not max == min. Why: a joint the
scripted expert never turns still spans a few microradians of IK round-off (wrist_2 in the
simulated demos: 3.3e-6 rad), and stretching that to [-1, 1] handed the model a channel that
carries no motion but does follow the demo's path: policies used it, and in closed loop, where
the arm's own wrist_2 reads differently, their first chunks fell apart (BENCHMARKS.md, fifth
attempt). Below a milliradian a joint has nothing to tell the policy.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

STILL_HALF_RANGE = 1e-3    # rad for joints (0.06 deg), mm-scale for metres: "does not move"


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
        moves = half > STILL_HALF_RANGE
        return (self.high + self.low) / 2, torch.where(moves, half, torch.ones_like(half)), moves

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        center, half, moves = self._center_half()
        return torch.where(moves, (x - center) / half, torch.zeros_like(x))

    def unnormalize(self, x: torch.Tensor) -> torch.Tensor:
        center, half, moves = self._center_half()
        return torch.where(moves, x * half + center, center.expand_as(x))

    def still(self) -> list[bool]:
        """Per dimension (flattened): whether it is treated as constant."""
        return (~self._center_half()[2]).flatten().tolist()

    def stats(self) -> dict[str, list[float]]:
        return {'min': self.low.tolist(), 'max': self.high.tolist()}
