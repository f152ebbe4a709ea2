# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""UR5 kinematics and joint limits from example-robot-data's ur5_robot.urdf, through Pinocchio."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import site
import sys

import numpy as np
import pinocchio

UR_JOINT_NAMES = (
    'shoulder_pan_joint',
    'shoulder_lift_joint',
    'elbow_joint',
    'wrist_1_joint',
    'wrist_2_joint',
    'wrist_3_joint',
)

_URDF_IN_SHARE = Path('example-robot-data/robots/ur_description/urdf/ur5_robot.urdf')


class KinematicsError(RuntimeError):
    """The robot description cannot be found or does not describe a UR5."""


def find_ur5_urdf() -> Path:
    """Locate ur5_robot.urdf from example-robot-data.

    Two installs are searched: the PyPI wheel (cmeel puts it under site-packages/cmeel.prefix)
    and a ROS install (``ros-jazzy-example-robot-data``, found through the ament index).

    :return: the URDF path.
    :raises KinematicsError: if neither install is present.
    """
    roots = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    for root in roots:
        candidate = Path(root) / 'cmeel.prefix' / 'share' / _URDF_IN_SHARE
        if candidate.is_file():
            return candidate
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('example-robot-data')).parent
        candidate = share / _URDF_IN_SHARE
        if candidate.is_file():
            return candidate
    except (ImportError, LookupError, ValueError):
        pass
    raise KinematicsError(
        'ur5_robot.urdf not found: install example-robot-data (pip install example-robot-data, '
        'or apt install ros-jazzy-example-robot-data), or pass an explicit URDF path')


@dataclass(frozen=True)
class JointLimits:
    """Per-joint position and velocity limits, in the order of ``names``."""

    names: tuple[str, ...]
    lower: np.ndarray     # (6,) rad
    upper: np.ndarray     # (6,) rad
    velocity: np.ndarray  # (6,) rad/s


class UR5Kinematics:
    """Forward kinematics of the UR5's tool0 in base_link, and the URDF joint limits.

    base_link is the frame the UR ROS driver reports tool poses in (the robot's own ``base``
    frame is base_link turned by pi about z).
    """

    BASE_FRAME = 'base_link'
    TOOL_FRAME = 'tool0'

    def __init__(self, urdf_path: str | Path | None = None) -> None:
        """Load the URDF.

        :param urdf_path: a UR5 URDF; None takes example-robot-data's ur5_robot.urdf.
        :raises KinematicsError: if the file is missing or lacks the six UR joints or tool0.
        """
        path = Path(urdf_path) if urdf_path else find_ur5_urdf()
        if not path.is_file():
            raise KinematicsError(f'URDF not found: {path}')
        try:
            self._model = pinocchio.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise KinematicsError(f'cannot parse URDF {path}: {exc}') from exc
        self.urdf_path = path
        missing = [n for n in UR_JOINT_NAMES if not self._model.existJointName(n)]
        if missing or not self._model.existFrame(self.TOOL_FRAME):
            raise KinematicsError(f'{path} is not a UR5 description: missing {missing or "tool0"}')
        # Pinocchio's configuration order is the URDF tree order; map it to UR_JOINT_NAMES.
        self._q_index = np.array(
            [self._model.joints[self._model.getJointId(n)].idx_q for n in UR_JOINT_NAMES])
        if self._model.nq != len(UR_JOINT_NAMES):
            raise KinematicsError(f'{path} has {self._model.nq} DoF, a UR5 has 6')
        self._data = self._model.createData()
        self._tool = self._model.getFrameId(self.TOOL_FRAME)
        self._base = self._model.getFrameId(self.BASE_FRAME)
        self.limits = JointLimits(
            names=UR_JOINT_NAMES,
            lower=np.asarray(self._model.lowerPositionLimit)[self._q_index].copy(),
            upper=np.asarray(self._model.upperPositionLimit)[self._q_index].copy(),
            velocity=np.asarray(self._model.velocityLimit)[self._q_index].copy(),
        )

    def tool0_pose(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pose of tool0 in base_link.

        :param positions: (6,) joint positions in UR_JOINT_NAMES order, rad.
        :return: position (3,) in m and orientation quaternion (4,) as x, y, z, w.
        """
        q = np.zeros(self._model.nq)
        q[self._q_index] = positions
        pinocchio.framesForwardKinematics(self._model, self._data, q)
        base = self._data.oMf[self._base]
        tool = base.actInv(self._data.oMf[self._tool])
        quat = pinocchio.Quaternion(tool.rotation).coeffs()  # x, y, z, w
        return np.array(tool.translation), np.array(quat)

    def _configuration(self, positions: np.ndarray) -> np.ndarray:
        q = np.zeros(self._model.nq)
        q[self._q_index] = positions
        return q

    def tool0_transform(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """tool0 in base_link as (rotation (3, 3), position (3,)); base_link is the world."""
        pinocchio.framesForwardKinematics(self._model, self._data, self._configuration(positions))
        tool = self._data.oMf[self._tool]
        return np.array(tool.rotation), np.array(tool.translation)

    def link_points(self, positions: np.ndarray) -> np.ndarray:
        """Origins of base, shoulder, upper arm, forearm, wrists and tool0 (8, 3): the polyline
        a renderer draws the arm with."""
        pinocchio.framesForwardKinematics(self._model, self._data, self._configuration(positions))
        names = ('base_link', 'shoulder_link', 'upper_arm_link', 'forearm_link', 'wrist_1_link',
                 'wrist_2_link', 'wrist_3_link', 'tool0')
        return np.array([self._data.oMf[self._model.getFrameId(n)].translation for n in names])

    def inverse(self, position: np.ndarray, rotation: np.ndarray, seed: np.ndarray,
                iterations: int = 200, tolerance: float = 1e-5) -> np.ndarray:
        """Joint positions putting tool0 at ``position`` with ``rotation`` (damped least
        squares from ``seed``, the previous configuration, so motion stays on one branch).

        :raises KinematicsError: if it does not converge (an unreachable target).
        """
        q = self._configuration(seed)
        target = pinocchio.SE3(np.asarray(rotation), np.asarray(position))
        for _ in range(iterations):
            pinocchio.framesForwardKinematics(self._model, self._data, q)
            current = self._data.oMf[self._tool]
            error = np.concatenate([target.translation - current.translation,
                                    pinocchio.log3(target.rotation @ current.rotation.T)])
            if np.linalg.norm(error) < tolerance:
                out = q[self._q_index]
                if np.any(out < self.limits.lower) or np.any(out > self.limits.upper):
                    raise KinematicsError(f'IK solution for {position} is outside the limits')
                return out
            jacobian = pinocchio.computeFrameJacobian(self._model, self._data, q, self._tool,
                                                      pinocchio.LOCAL_WORLD_ALIGNED)
            damping = 1e-4
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(6),
                                                error)
            q = q + step
        raise KinematicsError(f'IK did not converge to {np.round(position, 3)}')
