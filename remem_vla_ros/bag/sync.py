# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Resampling streams onto the policy's frame clock (DESIGN.md section 5). Pure numpy.

The grid runs at ``fps`` from the moment every stream has produced a message to the moment the
first stream ends. At each grid time every stream contributes its latest message at or before
it (never a future one: the policy cannot see the future either), and that message may be at
most ``max_age`` old; a grid point where some stream is older is stale.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Selection:
    """Which message of one stream each grid point uses, and how old it is there."""

    index: np.ndarray    # (G,) int64, position in the stream; -1 before its first message
    age_s: np.ndarray    # (G,) float64, inf where index is -1


def make_grid(first_ns: list[int], last_ns: list[int], fps: float) -> np.ndarray:
    """Grid times (G,) int64 ns from max(first) to min(last) inclusive, step 1/fps."""
    start, end = max(first_ns), min(last_ns)
    if end < start:
        return np.zeros(0, dtype=np.int64)
    period = 1e9 / fps
    count = int(np.floor((end - start) / period + 1e-9)) + 1
    return start + np.round(np.arange(count) * period).astype(np.int64)


def select(stamps_ns: np.ndarray, grid_ns: np.ndarray) -> Selection:
    """Latest message at or before each grid time; ``stamps_ns`` must be non-decreasing."""
    index = np.searchsorted(stamps_ns, grid_ns, side='right') - 1
    age = np.where(index >= 0, (grid_ns - stamps_ns[np.maximum(index, 0)]) / 1e9, np.inf)
    return Selection(index=index.astype(np.int64), age_s=age)


def held(stamps_ns: np.ndarray, values: np.ndarray, grid_ns: np.ndarray, before) -> np.ndarray:
    """Sample and hold: each grid time's value of the latest message at or before it
    (``stamps_ns`` non-decreasing), ``before`` where no message came yet."""
    index = select(stamps_ns, grid_ns).index
    return np.where(index >= 0, values[np.maximum(index, 0)], before)


def first_decrease(stamps_ns: np.ndarray) -> int | None:
    """Position of the first stamp earlier than its predecessor, or None if monotonic."""
    bad = np.flatnonzero(np.diff(stamps_ns) < 0)
    return int(bad[0]) + 1 if bad.size else None


def longest_fresh_run(stale: np.ndarray) -> tuple[int, int]:
    """[start, end) of the longest run of non-stale grid points (first one on ties)."""
    best, start = (0, 0), None
    for i, s in enumerate(np.append(stale, True)):
        if not s and start is None:
            start = i
        elif s and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    return best


def stale_stretches(stale: np.ndarray, grid_ns: np.ndarray) -> list[tuple[float, float]]:
    """Stale stretches as (start, end) seconds from the grid start, for the report."""
    out, start = [], None
    for i, s in enumerate(np.append(stale, False)):
        if s and start is None:
            start = i
        elif not s and start is not None:
            out.append((round(float(grid_ns[start] - grid_ns[0]) / 1e9, 3),
                        round(float(grid_ns[i - 1] - grid_ns[0]) / 1e9, 3)))
            start = None
    return out
