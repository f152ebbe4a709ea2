# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""A running task episode as the cameras see it: joint states in, frames and task state out.

The pure core of sim_scene_node (and of the in-process evaluation): it steps the world with the
arm's forward kinematics and the gripper's binary state, renders both cameras, and reports the
privileged task state and success.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from remem_vla_ros.sim.render import THIRD_PERSON, render, wrist_camera
from remem_vla_ros.sim.tasks import HOME, make_episode
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics


class Scene:

    def __init__(self, kinematics: UR5Kinematics, task: str, seed: int,
                 options: dict[str, Any] | None = None,
                 gripper_closed_threshold_rad: float = 0.4) -> None:
        self.kinematics = kinematics
        self.threshold = gripper_closed_threshold_rad
        self.episode_number = -1
        self.reset(task, seed, options)

    def reset(self, task: str, seed: int, options: dict[str, Any] | None = None) -> None:
        self.episode = make_episode(task, seed, **(options or {}))
        # Counts resets (0 the first episode), so a state of an earlier episode still in
        # flight after a reset is told apart from the new one's even when the seed repeats.
        self.episode_number += 1
        self.q = HOME.copy()
        self.steps = 0
        self.update(HOME, 0.0, 0.0)

    def update(self, joint_positions: np.ndarray, gripper_rad: float, dt: float) -> None:
        """Advance the world: the arm at ``joint_positions``, the finger joint at
        ``gripper_rad`` (closed above the threshold)."""
        self.q = np.asarray(joint_positions, dtype=np.float64)
        rotation, position = self.kinematics.tool0_transform(self.q)
        self.episode.world.step(rotation, position, gripper_rad > self.threshold, dt)
        self.episode.observe()
        self.steps += 1

    def frames(self) -> dict[str, np.ndarray]:
        """RGB 256x256 of both cameras, by the package's camera names."""
        rotation, position = self.kinematics.tool0_transform(self.q)
        world = self.episode.world
        return {'wrist': render(world, wrist_camera(rotation, position)),
                'third_person': render(world, THIRD_PERSON, self.kinematics.link_points(self.q))}

    def state(self) -> dict[str, Any]:
        e = self.episode
        world = e.world
        cause = e.failure()
        return {'task': e.task, 'seed': e.seed, 'episode_number': self.episode_number,
                'instruction': e.instruction,
                'success': not cause, 'cause': cause, 'progress': e.progress(),
                'chance': e.chance(),
                'time_s': round(world.time, 3), 'gripper_closed': world.gripper_closed,
                'tip': [round(float(v), 4) for v in world.tip],
                'blocks': {b.name: [round(float(v), 4) for v in b.xy] + [b.held]
                           for b in world.blocks},
                'buttons': {b.name: b.presses for b in world.buttons},
                'holds_s': {b.name: [round(h, 3) for h in b.holds] for b in world.buttons},
                'press_log': list(world.press_log), 'touch_log': list(world.touch_log),
                'info': dict(e.info)}
