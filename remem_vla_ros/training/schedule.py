# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The learning-rate schedule: linear warm-up, then cosine from lr to lr_min (the paper's
5e-5 -> 1e-7 over 150k steps)."""
from __future__ import annotations

import math


def lr_factor(step: int, steps: int, warmup: int, lr: float, lr_min: float) -> float:
    """Multiplier of the base lr after ``step`` optimizer steps."""
    if warmup and step < warmup:
        return (step + 1) / warmup
    progress = min(max(step - warmup, 0) / max(steps - warmup, 1), 1.0)
    floor = lr_min / lr
    return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * progress))
