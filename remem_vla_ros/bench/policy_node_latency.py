# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""policy_node tick latency, split, node overhead, and a soak: prints one JSON object.

Runs the real processes: mock_arm_node, and policy_node with a tiny-preset checkpoint built
here (random weights; latency does not depend on them), fed two 256x256 rgb8 cameras at 30 Hz
from this process. Reads the node's own /diagnostics (tick rate, latency p50/p99, the time
split into camera conversion, model forward, DDIM, smoothing and publish, overruns) and samples
its RSS every second. Node overhead = tick - model (forward + DDIM), as a fraction of the tick
and of the 100 ms period.
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import torch

from remem_vla_ros.model.checkpoint import CheckpointInfo, save_checkpoint
from remem_vla_ros.model.config import preset
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])


def build_checkpoint(path: Path, preset_name: str) -> Path:
    torch.manual_seed(0)
    config = preset(preset_name)
    policy = ReMemVLA(config)
    low, high = [*(HOME + 0.02), 0.0], [*(HOME + 0.05), 1.0]
    policy.set_normalization({'min': low, 'max': high}, {'min': low, 'max': high})
    return save_checkpoint(policy, path, CheckpointInfo(
        config, fps=10.0, joint_names=UR_JOINT_NAMES,
        extra={'tasks': ['benchmark'], 'image_size': 256}))


def run(duration_s: float = 60.0, preset_name: str = 'tiny', warmup_s: float = 10.0) -> int:
    from remem_vla_ros.ros.policy_probe import measure

    work = Path(tempfile.mkdtemp(prefix='policy-bench-'))
    checkpoint = build_checkpoint(work / 'ckpt', preset_name)
    final, samples, start_counts = measure(checkpoint, duration_s, warmup_s, work)
    tick = float(final['tick_ms_mean'])
    model = float(final['forward_ms_mean']) + float(final['ddim_ms_mean'])
    rss = np.array([r for _, r in samples])
    tail = max(1, len(rss) // 10)
    result = {
        'benchmark': 'policy_node', 'preset': preset_name, 'duration_s': duration_s,
        'tick_rate_hz': float(final['tick_rate_hz']),
        'latency_ms_p50': float(final['latency_ms_p50']),
        'latency_ms_p99': float(final['latency_ms_p99']),
        'split_ms_mean': {
            'input_conversion': float(final['conversion_ms_mean']),
            'forward': float(final['forward_ms_mean']), 'ddim': float(final['ddim_ms_mean']),
            'smoothing': float(final['smoothing_ms_mean']),
            'publish': float(final['publish_ms_mean']), 'tick': tick},
        'node_overhead_ms': round(tick - model, 3),
        'node_overhead_fraction_of_tick': round((tick - model) / tick, 4),
        'node_overhead_fraction_of_period': round((tick - model) / 100.0, 4),
        'ticks': int(final['executed_ticks']) - start_counts['executed_ticks'],
        'overruns': int(final['overruns']) - start_counts['overruns'],
        'rss_mb_start': round(float(rss[:tail].mean()), 1),
        'rss_mb_end': round(float(rss[-tail:].mean()), 1),
        'rss_growth_mb': round(float(rss[-tail:].mean() - rss[:tail].mean()), 1),
    }
    print(json.dumps(result, indent=2))
    return 0
