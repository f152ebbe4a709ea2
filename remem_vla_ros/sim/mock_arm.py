# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The mock UR5: kinematics + trajectory controller + gripper, stepped on one clock.

mock_arm_node is a thin ROS shell over this class; evaluation can step it in-process.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from remem_vla_ros.sim.gripper import GripperConfig, GripperModel
from remem_vla_ros.sim.trajectory_controller import (
    TrajectoryCommand, TrajectoryController, TrajectoryControllerConfig)
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

# A common UR5 "home": upper arm up, forearm forward, tool pointing down.
DEFAULT_HOME_RAD = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)


@dataclass(frozen=True)
class MockArmConfig:
    """Everything the mock arm needs; built from node parameters by one adapter."""

    urdf_path: str = ''
    joint_prefix: str = ''
    home_positions_rad: tuple[float, ...] = DEFAULT_HOME_RAD
    rate_hz: float = 125.0
    interpolate_from_desired_state: bool = True
    servo_delay_cycles: int = 2
    velocity_scale: float = 1.0
    gripper: GripperConfig = field(default_factory=GripperConfig)

    def __post_init__(self) -> None:
        if len(self.home_positions_rad) != 6:
            raise ValueError(f'home_positions_rad needs 6 values, got {self.home_positions_rad}')
        if not self.rate_hz > 0:
            raise ValueError(f'rate_hz must be > 0, got {self.rate_hz}')

    @property
    def controller(self) -> TrajectoryControllerConfig:
        return TrajectoryControllerConfig(
            control_period_s=1.0 / self.rate_hz,
            interpolate_from_desired_state=self.interpolate_from_desired_state,
            velocity_scale=self.velocity_scale,
            servo_delay_cycles=self.servo_delay_cycles)


@dataclass(frozen=True)
class MockArmState:
    """What the arm reports after a step: the /joint_states content and the tool0 pose."""

    time: float
    joint_names: tuple[str, ...]     # six arm joints, then the gripper joint
    positions: np.ndarray            # (7,)
    velocities: np.ndarray           # (7,)
    tool0_position: np.ndarray       # (3,) m, in base_link
    tool0_orientation: np.ndarray    # (4,) x, y, z, w


class MockArm:
    """A UR5 with a gripper that executes trajectories like the UR JTC."""

    def __init__(self, config: MockArmConfig) -> None:
        """Load the URDF and stand at home.

        :raises KinematicsError: if the URDF is unusable.
        :raises TrajectoryRejected: if the home pose is outside the joint limits.
        """
        self.config = config
        self.kinematics = UR5Kinematics(config.urdf_path or None)
        self.controller = TrajectoryController(
            config.controller, self.kinematics.limits, np.array(config.home_positions_rad),
            joint_prefix=config.joint_prefix)
        self.gripper = GripperModel(config.gripper)
        self.joint_names = (*self.controller.joint_names, config.gripper.joint_name)
        self._last_time: float | None = None

    def set_trajectory(self, command: TrajectoryCommand, now: float) -> None:
        """Replace the running trajectory; raises TrajectoryRejected and keeps the old one."""
        self.controller.set_trajectory(command, now)

    def command_gripper(self, values: list[float]) -> None:
        """Set the gripper target; raises GripperCommandRejected and keeps the old one."""
        self.gripper.command(values)

    def reset(self) -> None:
        """Teleport to home with the gripper open, as a simulator reset does."""
        self.controller.reset(np.array(self.config.home_positions_rad))
        self.gripper.reset()

    def step(self, now: float) -> MockArmState:
        """Advance controller and gripper to ``now`` and report the measured state."""
        dt = 0.0 if self._last_time is None else max(0.0, now - self._last_time)
        self._last_time = now
        measured = self.controller.update(now)
        self.gripper.update(dt)
        position, orientation = self.kinematics.tool0_pose(measured.positions)
        return MockArmState(
            time=now,
            joint_names=self.joint_names,
            positions=np.append(measured.positions, self.gripper.position),
            velocities=np.append(measured.velocities, self.gripper.velocity),
            tool0_position=position,
            tool0_orientation=orientation)
