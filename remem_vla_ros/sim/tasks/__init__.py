# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Memory tasks on the simulated table, one per memory kind of the paper, with scripted experts.

    spatial       where the block started              chance 1/3
    temporal      how long the button has been held    chance ~0.12 (best geometric release)
    episodic      how many pushes so far               chance 1/4   (best stopping rule)
    visual        the colour a light showed            chance 1/3
    sequential    which buttons are already pressed    chance 1/27
    long_horizon  visual + spatial over 60 s           chance 1/9

``make_episode(task, seed, **options)`` gives an Episode with the expert's plan;
``make_memoryless(...)`` the same episode planned by the memoryless oracle, which sees only
the current frame (and the instruction): where the frame cannot decide, it guesses as well as
any frame-only policy can, so its success rate is the task's chance level.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from remem_vla_ros.sim.tasks.common import Episode, HOME, READY, Task, Waypoint
from remem_vla_ros.sim.tasks.episodic import Episodic
from remem_vla_ros.sim.tasks.expert import Expert, expert_command, run_expert
from remem_vla_ros.sim.tasks.long_horizon import LongHorizon
from remem_vla_ros.sim.tasks.sequential import Sequential
from remem_vla_ros.sim.tasks.spatial import Spatial
from remem_vla_ros.sim.tasks.temporal import Temporal
from remem_vla_ros.sim.tasks.visual import Visual

REGISTRY: dict[str, Task] = {t.name: t for t in (
    Spatial(), Temporal(), Episodic(), Visual(), Sequential(), LongHorizon())}
TASKS = tuple(REGISTRY)

__all__ = ['Episode', 'Expert', 'HOME', 'READY', 'REGISTRY', 'TASKS', 'Waypoint',
           'answer_label', 'expert_command', 'make_episode', 'run_expert', 'task_options_help']


def make_episode(task: str, seed: int, memoryless: bool = False, **options: Any) -> Episode:
    """A seeded instance; ``options`` override task parameters (e.g. ``start_pad='left'``).

    :param memoryless: plan it as the memoryless oracle would (its guesses drawn from a
        generator seeded by ``seed`` too, so a run is reproducible).
    :raises ValueError: an unknown task or option, or a value out of range (named).
    """
    if task not in REGISTRY:
        raise ValueError(f'unknown task {task!r}; known: {", ".join(TASKS)}')
    spec = REGISTRY[task]
    rng = np.random.default_rng(seed)
    values = spec.read_options(options, rng)
    world, instruction, info = spec.build(rng, values)
    episode = Episode(task, seed, world, instruction, info, spec=spec)
    decisions = (spec.guess(info, np.random.default_rng([seed, 1])) if memoryless
                 else spec.truth(info))
    if memoryless:
        info['guess'] = decisions
    episode.waypoints = spec.plan(info, decisions)
    return episode


def answer_label(task: str, info: dict[str, Any]) -> str:
    """The answer memory must give in an episode, as a short stable text: what its expert
    decides from memory (spatial: ``return_pad=left``; sequential:
    ``presses=green,red,yellow``)."""
    truth = REGISTRY[task].truth(info)
    return ' '.join(f'{key}={",".join(map(str, value)) if isinstance(value, list) else value}'
                    for key, value in sorted(truth.items()))


def task_options_help() -> str:
    """Every task's options, for --help texts."""
    return '\n'.join(f'{name}: {", ".join(o.name for o in spec.options) or "none"}'
                     for name, spec in REGISTRY.items())
