# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Memory tasks on the simulated table, each with a scripted expert (IK through Pinocchio).

So far: ``spatial`` (the paper's put-block-back). The block starts on one of three pads; the
expert moves it to the centre, presses the button, and returns it to the pad it started on.
When it returns the block, the start pad looks like the other two: only memory can tell them
apart. A memoryless policy picks one of three: chance is 1/3.

An expert is a list of tip waypoints (x, y, z, gripper closed, seconds to reach); ``Expert``
turns them into joint targets per tick by IK from the previous target, so consecutive ticks stay
on one IK branch and the motion is the same across configurations except where the task's
memory decides.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
from remem_vla_ros.sim.world import TIP_OFFSET, Block, Button, Pad, World

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
PAD_XY = {'left': (0.55, 0.2), 'middle': (0.55, 0.0), 'right': (0.55, -0.2)}
CENTRE_XY = (0.38, 0.0)
BUTTON_XY = (0.38, 0.22)
CLEAR_Z = 0.15           # m, tip height when moving between places
GRASP_Z = 0.02


@dataclass(frozen=True)
class Waypoint:
    tip: tuple[float, float, float]
    closed: bool
    seconds: float


@dataclass
class Episode:
    """A task instance: the world, its instruction, how it is solved and judged."""

    task: str
    seed: int
    world: World
    instruction: str
    waypoints: list[Waypoint]
    info: dict = field(default_factory=dict)

    def success(self) -> bool:
        if self.task == 'spatial':
            block = self.world.block('block')
            start = next(p for p in self.world.pads if p.name == self.info['start_pad'])
            return self.info['visited_centre'] and self.world.buttons[0].presses >= 1 \
                and self.world.on_pad(block, start)
        raise ValueError(self.task)

    def observe(self) -> None:
        """Privileged task state, updated every step (what success needs to know)."""
        if self.task == 'spatial':
            block = self.world.block('block')
            if not block.held and np.linalg.norm(block.xy - np.array(CENTRE_XY)) < 0.03:
                self.info['visited_centre'] = True


def _pick(xy, seconds: float = 1.5) -> list[Waypoint]:
    x, y = xy
    return [Waypoint((x, y, CLEAR_Z), False, seconds), Waypoint((x, y, GRASP_Z), False, 0.8),
            Waypoint((x, y, GRASP_Z), True, 0.7), Waypoint((x, y, CLEAR_Z), True, 0.8)]


def _place(xy, seconds: float = 1.5) -> list[Waypoint]:
    x, y = xy
    return [Waypoint((x, y, CLEAR_Z), True, seconds), Waypoint((x, y, GRASP_Z), True, 0.8),
            Waypoint((x, y, GRASP_Z), False, 0.7), Waypoint((x, y, CLEAR_Z), False, 0.8)]


def _press(xy) -> list[Waypoint]:
    x, y = xy
    return [Waypoint((x, y, CLEAR_Z), False, 1.2), Waypoint((x, y, 0.01), False, 0.8),
            Waypoint((x, y, CLEAR_Z), False, 0.8)]


TASKS = ('spatial',)
CHANCE = {'spatial': 1 / 3}


def memoryless_return(episode: Episode, rng: np.random.Generator) -> None:
    """The memoryless oracle's episode: it does everything the current frame shows, but when
    the block must go back, the frame no longer shows where from, so it picks a pad at random."""
    guess = str(rng.choice(list(PAD_XY)))
    episode.waypoints[-4:] = _place(PAD_XY[guess])
    episode.info['guess'] = guess


def make_episode(task: str, seed: int, **options) -> Episode:
    """A seeded instance; ``options`` override task parameters (e.g. ``start_pad='left'``)."""
    if task not in TASKS:
        raise ValueError(f'unknown task {task!r}; known: {TASKS}')
    rng = np.random.default_rng(seed)
    pads = [Pad(name, np.array(xy)) for name, xy in PAD_XY.items()]
    start = options.get('start_pad') or str(rng.choice(list(PAD_XY)))
    if start not in PAD_XY:
        raise ValueError(f'start_pad must be one of {list(PAD_XY)}, got {start!r}')
    world = World(blocks=[Block('block', (40, 90, 220), np.array(PAD_XY[start], dtype=float))],
                  pads=pads, buttons=[Button('button', np.array(BUTTON_XY))])
    waypoints = [*_pick(PAD_XY[start]), *_place(CENTRE_XY), *_press(BUTTON_XY),
                 *_pick(CENTRE_XY), *_place(PAD_XY[start])]
    return Episode(task, seed, world, 'put the block back where it was', waypoints,
                   {'start_pad': start, 'visited_centre': False})


class Expert:
    """Joint targets (6,) and gripper state per tick along an episode's waypoints."""

    def __init__(self, episode: Episode, kinematics: UR5Kinematics, fps: float = 10.0) -> None:
        self.kinematics = kinematics
        self.rotation, _ = kinematics.tool0_transform(HOME)     # tool pointing down
        self.fps = fps
        q = HOME.copy()
        self.keyframes = [(0.0, q, False)]
        t = 0.0
        for w in episode.waypoints:
            tool = np.array(w.tip) - self.rotation[:, 2] * TIP_OFFSET
            q = kinematics.inverse(tool, self.rotation, q)
            t += w.seconds
            self.keyframes.append((t, q, w.closed))
        self.duration = t

    def at(self, t: float) -> tuple[np.ndarray, bool]:
        """Joint targets and gripper at time t: linear in joint space between keyframes; the
        gripper takes a keyframe's state from the start of the segment leading to it, so a
        grasp or release happens during the hold at the place, with time for the fingers
        (the 2F-85 takes 0.6 s) before the arm moves on."""
        for (t0, q0, _), (t1, q1, closed) in zip(self.keyframes, self.keyframes[1:]):
            if t <= t1:
                a = (t - t0) / max(t1 - t0, 1e-9)
                return q0 + max(a, 0.0) * (q1 - q0), closed
        return self.keyframes[-1][1], self.keyframes[-1][2]


def expert_command(expert: Expert, t: float, horizon_s: float = 1.0, hz: float = 10.0):
    """What a teleoperation client streams at ``t``: the next ``horizon_s`` of the expert's
    joint path as a trajectory (positions only; the controller bridges from its own command),
    and the gripper state now."""
    from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
    from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES
    steps = np.arange(1, int(round(horizon_s * hz)) + 1) / hz
    points = [TrajectoryPoint(float(dt), list(expert.at(t + dt)[0])) for dt in steps]
    return TrajectoryCommand(list(UR_JOINT_NAMES), points), expert.at(t)[1]


def run_expert(episode: Episode, kinematics: UR5Kinematics, fps: float = 10.0,
               arm_lag_steps: int = 0) -> bool:
    """Play the expert in the kinematic world (the arm at its targets). :return: success."""
    expert = Expert(episode, kinematics, fps)
    steps = int(np.ceil(expert.duration * fps)) + 5
    for k in range(steps + 1):
        q, closed = expert.at(k / fps)
        rotation, position = kinematics.tool0_transform(q)
        episode.world.step(rotation, position, closed, 1.0 / fps)
        episode.observe()
    return episode.success()
