# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Feature statistics as LeRobot v3.0 stores them: min, max, mean, std, count, q01 ... q99.

Per episode they are exact. Across episodes min, max, mean and std combine exactly (pooled
variance); quantiles are the count-weighted mean of the episodes' quantiles, the same
approximation LeRobot's aggregation makes, so appending episodes never re-reads old data.
"""
from __future__ import annotations

import numpy as np

from remem_vla_ros.data.chunks import chunk_indices

QUANTILES = {'q01': 0.01, 'q10': 0.10, 'q50': 0.50, 'q90': 0.90, 'q99': 0.99}
STAT_NAMES = ('min', 'max', 'mean', 'std', 'count', *QUANTILES)


def compute_stats(values: np.ndarray) -> dict[str, list]:
    """(N, D) samples -> per-dimension stats; count is N."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 1:
        values = values[:, None]
    if values.shape[0] == 0:
        raise ValueError('statistics of an empty feature')
    stats = {'min': values.min(0), 'max': values.max(0), 'mean': values.mean(0),
             'std': values.std(0)}
    for name, q in QUANTILES.items():
        stats[name] = np.quantile(values, q, axis=0)
    out = {k: v.tolist() for k, v in stats.items()}
    out['count'] = [int(values.shape[0])]
    return out


def chunk_range(state: np.ndarray, action: np.ndarray, chunk_size: int,
                relative_joints: int) -> dict[str, list]:
    """Per chunk step and dimension, the min and max of one episode's action chunks with the
    first ``relative_joints`` dimensions relative to the state they start from: the stats of
    what the diffusion head models with action_frame 'relative'. Chunks are those training
    streams, ``action[t : t + K]`` with the last action repeated past the end.

    :return: ``{'min': (K, A), 'max': (K, A)}`` as nested lists; combine episodes with an
        elementwise min and max.
    """
    state, action = np.asarray(state, np.float64), np.asarray(action, np.float64)
    chunks = action[chunk_indices(np.arange(len(action)), chunk_size, len(action))]  # (T, K, A)
    chunks[..., :relative_joints] -= state[:, None, :relative_joints]
    return {'min': chunks.min(0).tolist(), 'max': chunks.max(0).tolist()}


def image_stats(pixels: np.ndarray, frames: int) -> dict[str, list]:
    """uint8 (M, 3) pixel samples -> per-channel stats in [0, 1], shaped (3, 1, 1) like
    LeRobot's; count is the number of frames they were sampled from."""
    stats = compute_stats(pixels.astype(np.float64) / 255.0)
    out = {k: [[[v]] for v in stats[k]] for k in stats if k != 'count'}
    out['count'] = [int(frames)]
    return out


def aggregate_stats(parts: list[dict[str, list]]) -> dict[str, list]:
    """Combine per-episode stats of one feature (same shapes)."""
    counts = np.array([p['count'][0] for p in parts], dtype=np.float64)
    weights = counts / counts.sum()

    def stacked(name: str) -> np.ndarray:
        return np.stack([np.asarray(p[name], dtype=np.float64) for p in parts])

    def expand(w: np.ndarray, like: np.ndarray) -> np.ndarray:
        return w.reshape(-1, *([1] * (like.ndim - 1)))

    means = stacked('mean')
    mean = (expand(weights, means) * means).sum(0)
    variance = (expand(weights, means) * (stacked('std') ** 2 + (means - mean) ** 2)).sum(0)
    out = {'min': stacked('min').min(0).tolist(), 'max': stacked('max').max(0).tolist(),
           'mean': mean.tolist(), 'std': np.sqrt(variance).tolist(),
           'count': [int(counts.sum())]}
    for name in QUANTILES:
        q = stacked(name)
        out[name] = (expand(weights, q) * q).sum(0).tolist()
    return out
