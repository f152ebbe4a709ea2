# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Fixed sinusoidal embeddings of integer positions or diffusion timesteps."""
from __future__ import annotations

import math

import torch


def sinusoid(positions: torch.Tensor, width: int) -> torch.Tensor:
    """(...,) integers -> (..., width) fixed sin/cos features (width even)."""
    half = width // 2
    freq = torch.exp(-math.log(10000.0) * torch.arange(half, device=positions.device) / half)
    angle = positions.float()[..., None] * freq
    return torch.cat([angle.sin(), angle.cos()], dim=-1)
