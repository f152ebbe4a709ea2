# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The scripted expert: an episode's tip waypoints as joint targets per tick, by IK.

``Expert`` solves IK for each waypoint from the previous solution, so consecutive targets stay
on one IK branch and the motion is the same across configurations except where the task's
memory decides.
"""
from __future__ import annotations

import numpy as np

from remem_vla_ros.sim.tasks.common import Episode, HOME
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
from remem_vla_ros.sim.world import tool_position_for


class Expert:
    """Joint targets (6,) and gripper state per tick along an episode's waypoints."""

    def __init__(self, episode: Episode, kinematics: UR5Kinematics, fps: float = 10.0,
                 start: np.ndarray | None = None) -> None:
        """:param start: the joints the plan starts from (None: HOME); a takeover starts the
            expert's remaining plan from wherever the policy left the arm (sim/takeover.py)."""
        self.kinematics = kinematics
        self.rotation, _ = kinematics.tool0_transform(HOME)     # tool pointing down
        self.fps = fps
        q = HOME.copy() if start is None else np.asarray(start, dtype=np.float64).copy()
        self.keyframes = [(0.0, q, False)]
        t = 0.0
        for w in episode.waypoints:
            tool = tool_position_for(w.tip, self.rotation)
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


def expert_command(expert: Expert, t: float, horizon_s: float = 1.0, hz: float = 10.0,
                   offset=None):
    """What a teleoperation client streams at ``t``: the next ``horizon_s`` of the expert's
    joint path as a trajectory (positions only; the controller bridges from its own command),
    and the gripper state now.

    :param offset: t -> (6,) rad added to the path (sim/perturbation.py), or None.
    """
    from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
    from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES
    steps = np.arange(1, int(round(horizon_s * hz)) + 1) / hz
    points = [TrajectoryPoint(float(dt), list(expert.at(t + dt)[0] + (
        0.0 if offset is None else offset(t + dt)))) for dt in steps]
    return TrajectoryCommand(list(UR_JOINT_NAMES), points), expert.at(t)[1]


def run_expert(episode: Episode, kinematics: UR5Kinematics, fps: float = 10.0) -> bool:
    """Play the plan in the kinematic world (the arm exactly at its targets). :return: success.
    """
    expert = Expert(episode, kinematics, fps)
    steps = int(np.ceil(expert.duration * fps)) + 5
    for k in range(steps + 1):
        q, closed = expert.at(k / fps)
        rotation, position = kinematics.tool0_transform(q)
        episode.world.step(rotation, position, closed, 1.0 / fps)
        episode.observe()
    return episode.success()
