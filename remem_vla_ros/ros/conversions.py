# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Message <-> pure-core conversions. No validation here: the cores judge what they receive."""
from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from remem_vla_ros.sim.mock_arm import MockArmState
from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint


def time_to_seconds(stamp: Time | Duration) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def time_to_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _sec_nanosec(ns: int) -> dict:
    return dict(zip(('sec', 'nanosec'), divmod(int(ns), 1_000_000_000)))


def ns_to_time(ns: int) -> Time:
    return Time(**_sec_nanosec(ns))


def seconds_to_time(seconds: float) -> Time:
    return Time(**_sec_nanosec(round(seconds * 1e9)))


def seconds_to_duration(seconds: float) -> Duration:
    return Duration(**_sec_nanosec(round(seconds * 1e9)))


def trajectory_command_from_msg(msg: JointTrajectory) -> TrajectoryCommand:
    """Copy a JointTrajectory into the controller's plain form, sizes and all, unchecked."""
    return TrajectoryCommand(
        joint_names=list(msg.joint_names),
        points=[TrajectoryPoint(
            time_from_start=time_to_seconds(p.time_from_start),
            positions=list(p.positions), velocities=list(p.velocities),
            accelerations=list(p.accelerations), effort=list(p.effort))
            for p in msg.points],
        stamp=time_to_seconds(msg.header.stamp))


def trajectory_msg_from_command(command: TrajectoryCommand) -> JointTrajectory:
    """The inverse of trajectory_command_from_msg, for clients and tests."""
    msg = JointTrajectory()
    msg.header.stamp = seconds_to_time(command.stamp)
    msg.joint_names = list(command.joint_names)
    for p in command.points:
        msg.points.append(JointTrajectoryPoint(
            positions=[float(x) for x in p.positions],
            velocities=[float(x) for x in p.velocities],
            accelerations=[float(x) for x in p.accelerations],
            effort=[float(x) for x in p.effort],
            time_from_start=seconds_to_duration(p.time_from_start)))
    return msg


def joints_from_msg(msg: JointState, joints: Sequence[str], gripper: str
                    ) -> tuple[np.ndarray, float] | None:
    """(positions of ``joints`` in that order, the ``gripper`` joint or 0.0) from a JointState
    with names in any order and extra joints; None if a joint is missing or the sizes differ."""
    index = {n: i for i, n in enumerate(msg.name)}
    if len(msg.position) != len(msg.name) or not all(j in index for j in joints):
        return None
    q = np.array([msg.position[index[j]] for j in joints])
    return q, float(msg.position[index[gripper]]) if gripper in index else 0.0


def joint_state_msg(state: MockArmState, stamp: Time) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(state.joint_names)
    msg.position = state.positions.tolist()
    msg.velocity = state.velocities.tolist()
    return msg


def tool0_pose_msg(state: MockArmState, stamp: Time, frame_id: str) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    p, q = state.tool0_position, state.tool0_orientation
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    return msg
