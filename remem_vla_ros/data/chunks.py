# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Which rows of an episode make the action chunk at a frame: the one rule that training
(streaming.py), the relative-frame stats (stats.py) and the keyframes (keyframes.py) share."""
from __future__ import annotations

import numpy as np


def chunk_indices(start: int | np.ndarray, chunk_size: int, length: int) -> np.ndarray:
    """Rows start .. start + K - 1 of an episode of ``length`` frames, clipped to its last row
    (past the end the last action repeats; training masks those steps out of the loss).

    :param start: a frame, or an array of frames (the result gets a trailing K axis).
    """
    return np.minimum(np.asarray(start)[..., None] + np.arange(chunk_size), length - 1)
