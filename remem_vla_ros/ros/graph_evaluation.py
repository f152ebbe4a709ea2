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

import numpy as np

from remem_vla_ros.control.controller import ControllerConfig
from remem_vla_ros.ros.sim_graph import SimGraph, STREAM_HZ
from remem_vla_ros.sim.evaluation import (check_schedule_phase, episode_duration, Outcome,
                                          summarize, TAIL_S, write_timeline)
from remem_vla_ros.sim.strip import write_strip
from remem_vla_ros.sim.tasks import Expert, make_episode
from remem_vla_ros.sim.timeline import Timeline
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

CAMERA_TOPIC = '/third_person_camera/color/image_raw'


class _Filmstrip:
    """Third-person frames as the camera topic delivers them, one every ``period_s`` of the
    scene's clock, written as one image strip per episode."""

    def __init__(self, graph: SimGraph, period_s: float) -> None:
        from sensor_msgs.msg import Image
        self.graph = graph
        self.period_s = period_s
        self.latest = None
        graph.node.create_subscription(Image, CAMERA_TOPIC, self._on_image, 5)
        self.start()

    def _on_image(self, msg) -> None:
        self.latest = msg

    def start(self) -> None:
        self.frames: list[tuple[float, np.ndarray]] = []
        self.next_s = 0.0

    def __call__(self) -> None:
        t = self.graph.scene_time()
        if self.latest is not None and t >= self.next_s:
            msg = self.latest
            self.frames.append((t, np.frombuffer(bytes(msg.data), np.uint8).reshape(
                msg.height, msg.width, 3).copy()))
            self.next_s += self.period_s

    def write(self, path: Path, title: str) -> None:
        write_strip(path, self.frames, title)


def policy_parameters(execute_ticks: int | None, ddim_steps: int | None = None,
                      stamp_trajectories: bool | None = None,
                      schedule_phase: str = 'locked') -> dict[str, Any]:
    """policy_node's parameters for a graph started here (None: the node's default;
    ``schedule_phase`` 'random' sets draw_schedule_phase, 'locked' leaves it off)."""
    check_schedule_phase(schedule_phase)
    given = {'execute_ticks': execute_ticks, 'ddim_steps': ddim_steps,
             'smoothing.stamp_trajectories': stamp_trajectories,
             'draw_schedule_phase': True if schedule_phase == 'random' else None}
    return {name: value for name, value in given.items() if value is not None}


def evaluate_ros(task: str, episodes: int, policy: str, seed: int = 0,
                 options: dict[str, Any] | None = None, checkpoint: str | None = None,
                 progress: bool = True, max_duration_s: float | None = None,
                 log_dir: Path | None = None, strips: Path | None = None,
                 graph: SimGraph | None = None, execute_ticks: int | None = None,
                 seeds: list[int] | None = None,
                 ddim_steps: int | None = None,
                 timelines: Path | None = None,
                 stamp_trajectories: bool | None = None,
                 schedule_phase: str = 'locked') -> dict[str, Any]:
    """:param strips: write an image strip of each episode's third-person view here.
    :param graph: a running SimGraph to use (its policy_node if it has one), e.g. to run
        several tasks on one set of processes; None starts one for these episodes.
    :param execute_ticks: policy_node's execute_ticks for a graph started here (None: its
        default).
    :param ddim_steps: policy_node's ddim_steps for a graph started here (None: its default,
        the checkpoint's).
    :param stamp_trajectories: policy_node's smoothing.stamp_trajectories for a graph started
        here (None: its default).
    :param schedule_phase: for a graph started here, 'random' has policy_node draw each
        episode's schedule phase from its seed, as fast mode does (sim/evaluation.py
        run_episode); 'locked', every schedule starts at the episode's first tick.
    :param seeds: the episodes' seeds (``episodes`` of them); None: ``seed``, ``seed + 1``, ...
    :param timelines: write each episode's timeline here, from sim_scene_node's task states
        (sim/timeline.py; 30 a second, where fast mode's has every control step's changes)."""
    if seeds is not None and len(seeds) != episodes:
        raise ValueError(f'{len(seeds)} seeds for {episodes} episodes')
    if graph is None:
        with SimGraph(task, log_dir=log_dir,
                      policy_parameters=policy_parameters(execute_ticks, ddim_steps,
                                                          stamp_trajectories, schedule_phase),
                      checkpoint=checkpoint if policy == 'checkpoint' else None) as graph:
            return evaluate_ros(task, episodes, policy, seed, options, checkpoint, progress,
                                max_duration_s, log_dir, strips, graph, seeds=seeds,
                                timelines=timelines)
    from tqdm import tqdm

    options = options or {}
    kinematics = UR5Kinematics()
    outcomes = []
    graph.task = task
    film = _Filmstrip(graph, 1.0) if strips is not None else None
    for e in tqdm(range(episodes), desc=f'eval {task} (ros)', disable=not progress):
        episode_seed = seeds[e] if seeds is not None else seed + e
        episode = make_episode(task, episode_seed, policy == 'memoryless-oracle', **options)
        if film is not None:
            film.start()
        if policy == 'checkpoint':
            duration = max_duration_s or episode_duration(task, episode_seed, options,
                                                          kinematics)
            graph.start_episode(options, episode_seed, episode.instruction)
            chunks_before = graph.chunks
            final = graph.run_policy(duration, film)
            chunks = graph.chunks - chunks_before
        else:
            expert = Expert(episode, kinematics, STREAM_HZ)
            duration = expert.duration + TAIL_S
            graph.start_episode(options, episode_seed)
            final = graph.stream_expert(expert, duration, film)
            chunks = None
        outcomes.append(Outcome(episode_seed, bool(final['success']), final['cause'],
                                duration, final, chunks))
        if timelines is not None:
            timeline = Timeline()
            for state in list(graph.states):
                timeline.add(state)
            # Where each executed chunk was heading, as policy_node's gripper reads it.
            threshold = graph.policy_parameters.get('gripper.command_threshold',
                                                    ControllerConfig.gripper_threshold)
            for time_s, chunk, closed_before in list(graph.executed_chunks):
                timeline.add_chunk(time_s, chunk, kinematics, threshold, closed_before)
            write_timeline(timeline, timelines, task, outcomes[-1], 'ros')
        if film is not None:
            film.write(Path(strips) / f'{task}_{episode_seed}.png',
                       f'{task} seed {episode_seed}: '
                       f'{"success" if final["success"] else final["cause"]}')
    result = summarize(task, policy if policy != 'checkpoint' else checkpoint, 'ros', outcomes)
    if policy == 'checkpoint':
        result['policy_timing'] = policy_timing(graph.policy_diagnostics)
        result['policy_parameters'] = dict(graph.policy_parameters)     # beyond its defaults
        drawn = graph.policy_parameters.get('draw_schedule_phase', False)
        result['schedule_phase'] = 'random' if drawn else 'locked'
        result['arm'] = {k: float(v) for k, v in graph.arm_diagnostics.items() if k in ARM_KEYS}
    return result


# What the real clock did to the policy, from policy_node's /diagnostics (over its last ticks;
# the tick counts over its life: how many ticks could not pair the joints with the frames).
TIMING_KEYS = ('tick_rate_hz', 'latency_ms_p50', 'latency_ms_p99', 'overruns', 'tick_ms_mean',
               'forward_ms_mean', 'ddim_ms_mean', 'joint_states_age_ms_mean', 'executed_ticks',
               'unpaired_ticks', 'late_publishes')


# What the mock arm saw of the commands: its rejections, and how late stamped ones arrived.
ARM_KEYS = ('accepted', 'rejected_total', 'stamp_delay_ms_mean', 'stamp_delay_ms_max')


def policy_timing(diagnostics: dict[str, str]) -> dict[str, float]:
    """The timing values of policy_node's latest diagnostics (frame ages included)."""
    return {k: float(v) for k, v in diagnostics.items()
            if k in TIMING_KEYS or k.startswith('frame_age_ms.')}
