# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Simulation speed: render time per camera-frame pair, and fast-mode episodes per minute for
the scripted expert and a tiny-preset checkpoint (random weights: speed only). Prints JSON."""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from remem_vla_ros.model.checkpoint import CheckpointInfo, save_checkpoint
from remem_vla_ros.model.config import preset
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.sim.evaluation import run_episode
from remem_vla_ros.sim.scene import Scene
from remem_vla_ros.sim.tasks import HOME, Expert, make_episode
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics, UR_JOINT_NAMES


def run(task: str = 'spatial', episodes: int = 5) -> int:
    kinematics = UR5Kinematics()
    scene = Scene(kinematics, task, 0)
    expert = Expert(make_episode(task, 0), kinematics)
    times = []
    for k in range(300):
        q, closed = expert.at(k / 30)
        scene.update(q, 0.8 if closed else 0.0, 1 / 30)
        start = time.perf_counter()
        scene.frames()
        times.append((time.perf_counter() - start) * 1e3)
    start = time.perf_counter()
    for seed in range(episodes):
        run_episode(task, seed, 'expert', kinematics=kinematics)
    expert_s = (time.perf_counter() - start) / episodes
    torch.manual_seed(0)
    config = preset('tiny')
    policy = ReMemVLA(config)
    low, high = [*(HOME - 0.02), 0.0], [*(HOME + 0.02), 1.0]
    policy.set_normalization({'min': low, 'max': high}, {'min': low, 'max': high})
    path = save_checkpoint(policy, Path(tempfile.mkdtemp()) / 'ckpt', CheckpointInfo(
        config, joint_names=UR_JOINT_NAMES, extra={'image_size': 256}))
    from remem_vla_ros.inference.runner import PolicyRunner
    runner = PolicyRunner(path)
    torch.set_num_threads(1)
    episode_s = 20.0
    start = time.perf_counter()
    for seed in range(max(1, episodes // 2)):
        run_episode(task, seed, 'checkpoint', runner=runner, kinematics=kinematics,
                    max_duration_s=episode_s)
    checkpoint_s = (time.perf_counter() - start) / max(1, episodes // 2)
    print(json.dumps({
        'benchmark': 'sim', 'task': task,
        'render_pair_ms_p50': round(float(np.percentile(times, 50)), 3),
        'render_pair_ms_p99': round(float(np.percentile(times, 99)), 3),
        'expert_episode_sim_s': round(expert.duration + 1.0, 1),
        'expert_fast_episodes_per_min': round(60 / expert_s, 1),
        'checkpoint_episode_sim_s': episode_s,
        'checkpoint_fast_episodes_per_min': round(60 / checkpoint_s, 2),
        'checkpoint_speed_vs_real_time': round(episode_s / checkpoint_s, 2),
        'torch_threads': torch.get_num_threads()}, indent=2))
    return 0
