# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Takeover demos (DAgger, Ross et al. 2011): a checkpoint drives an episode, and once the steps
before the memory decision are done the scripted expert takes the arm from wherever the
policy left it and finishes the task.

Why: a policy trained on the expert's demos decides the spatial return from its own history
(its timing, its path), which the demos never show; teacher-forced on demos it names the start
pad in ~80 % of episodes, closed loop it brings the block back in ~55 % (BENCHMARKS.md,
seventeenth attempt). A takeover demo is the policy's own history up to the takeover and the
expert's answer after it, so training on them teaches the decision from the histories the
policy makes.

The takeover comes a random delay (uniform in [``min_delay_s``, ``max_delay_s``], drawn from
the episode's seed) after the task's ``finish`` plan first exists (spatial: once the button has
been pressed), at the first tick after it with the tip at clearance height. So the expert takes
over before the policy's own re-grasp or after it, with the block in the gripper at the
decision, but never halfway down: the first takeover demos did, and the expert's lift and
second descent there taught a fine-tuned policy to hover above the block (BENCHMARKS.md,
eighteenth attempt). The expert's plan
starts from the arm's joints at the takeover and streams 1 s trajectories at 10 Hz, as in a
plain demo. The episode ends TAIL_S after the plan, or at ``max_duration_s`` if the policy never
gets there (the demo then fails: it shows no takeover).
"""
from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from remem_vla_ros.sim.evaluation import POLICY_HZ, TAIL_S, CheckpointPolicy
from remem_vla_ros.sim.tasks import REGISTRY, Expert, expert_command
from remem_vla_ros.sim.tasks.common import CLEAR_Z, CLEARANCE_TOLERANCE

DEFAULT_MAX_DELAY_S = 5.0
EXTRA_S = 10.0           # beyond the expert's demo length, the policy's time to get there


@dataclass(frozen=True)
class Takeover:
    """When the expert takes over: a delay uniform in [min_delay_s, max_delay_s] after it can."""

    max_delay_s: float = DEFAULT_MAX_DELAY_S
    min_delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.max_delay_s <= 30:
            raise ValueError(f'takeover delay must be in [0, 30] s, got {self.max_delay_s:g}')
        if not 0 <= self.min_delay_s <= self.max_delay_s:
            raise ValueError(f'the shortest takeover delay must be in [0, {self.max_delay_s:g}]'
                             f' s, got {self.min_delay_s:g}')


def check_task(task: str) -> None:
    """:raises ValueError: the task has no takeover plan (named, with those that have one)."""
    if not REGISTRY[task].supports_takeover:
        able = [name for name, spec in REGISTRY.items() if spec.supports_takeover]
        raise ValueError(f'task {task} has no takeover plan; takeover demos exist for: '
                         f'{", ".join(able)}')


class TakeoverPolicy(CheckpointPolicy):
    """A checkpoint's ticks until the takeover, the expert's after it."""

    def __init__(self, runner, scene, duration_s: float, kinematics, takeover: Takeover,
                 execute_ticks: int | None = None) -> None:
        check_task(scene.episode.task)
        super().__init__(runner, scene, duration_s + EXTRA_S, execute_ticks=execute_ticks)
        self.kinematics = kinematics
        self.delay_s = float(np.random.default_rng([scene.episode.seed, 3]).uniform(
            takeover.min_delay_s, takeover.max_delay_s))
        self.ready_at: float | None = None      # when the expert's finish plan first existed
        self.expert: Expert | None = None
        # The expert's last gripper command; None until its first tick, which always sends its
        # own: the policy's last command may still be under way (a close the finger joint does
        # not show yet).
        self.closed: bool | None = None
        self.ends_at = self.duration

    def _take_over(self, t: float, state) -> None:
        episode = self.scene.episode
        plan = episode.spec.finish(episode, episode.world.tip)
        self.expert = Expert(SimpleNamespace(waypoints=plan), self.kinematics, POLICY_HZ,
                             start=state.positions[:6])
        self.taken_at = t
        self.in_flight.clear()            # the policy's commands not yet delivered are void
        self.ends_at = min(self.duration, t + self.expert.duration + TAIL_S)

    def act(self, t: float, state) -> None:
        if self.expert is None:
            episode = self.scene.episode
            if self.ready_at is None and \
                    episode.spec.finish(episode, episode.world.tip) is not None:
                self.ready_at = t
            if self.ready_at is not None and t + 1e-9 >= self.ready_at + self.delay_s and \
                    episode.world.tip[2] >= CLEAR_Z - CLEARANCE_TOLERANCE:
                self._take_over(t, state)
            else:
                super().act(t, state)
                return
        command, want = expert_command(self.expert, t - self.taken_at, hz=POLICY_HZ)
        self.in_flight.append((t, 'trajectory', command))
        if want != self.closed:
            self.in_flight.append((t, 'gripper', [1.0 if want else 0.0]))
            self.closed = want

    def finished(self, t: float) -> bool:
        return t + 1e-9 >= self.ends_at
