# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``eval --mode ros``: closed-loop episodes through the real processes, in real time.

mock_arm_node, sim_scene_node and (for a checkpoint) policy_node run as processes; each
episode resets them through their services, then either policy_node drives (enabled through
~/enable for the episode's length on the scene's clock) or the expert / memoryless oracle
streams trajectories as gen-demos does. Outcomes come from sim_scene_node's ~/task_state, and
the result has the same shape as fast mode's, so the two can be compared seed by seed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from remem_vla_ros.ros.sim_graph import SimGraph, STREAM_HZ
from remem_vla_ros.sim.evaluation import episode_duration, Outcome, summarize, TAIL_S
from remem_vla_ros.sim.tasks import Expert, make_episode
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics


def evaluate_ros(task: str, episodes: int, policy: str, seed: int = 0,
                 options: dict[str, Any] | None = None, checkpoint: str | None = None,
                 progress: bool = True, max_duration_s: float | None = None,
                 log_dir: Path | None = None) -> dict[str, Any]:
    from tqdm import tqdm

    options = options or {}
    kinematics = UR5Kinematics()
    outcomes = []
    with SimGraph(task, log_dir=log_dir,
                  checkpoint=checkpoint if policy == 'checkpoint' else None) as graph:
        for e in tqdm(range(episodes), desc=f'eval {task} (ros)', disable=not progress):
            episode_seed = seed + e
            episode = make_episode(task, episode_seed, policy == 'memoryless-oracle', **options)
            if policy == 'checkpoint':
                duration = max_duration_s or episode_duration(task, episode_seed, options,
                                                              kinematics)
                graph.start_episode(options, episode_seed, episode.instruction)
                chunks_before = graph.chunks
                final = graph.run_policy(duration)
                chunks = graph.chunks - chunks_before
            else:
                chunks = None
                expert = Expert(episode, kinematics, STREAM_HZ)
                duration = expert.duration + TAIL_S
                graph.start_episode(options, episode_seed)
                final = graph.stream_expert(expert, duration)
            outcomes.append(Outcome(episode_seed, bool(final['success']), final['cause'],
                                    duration, final, chunks))
    return summarize(task, policy if policy != 'checkpoint' else checkpoint, 'ros', outcomes)
