# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""UR5 kinematics: Pinocchio FK of tool0 against the UR5's published DH parameters."""
import numpy as np
import pytest

from remem_vla_ros.sim.ur5_kinematics import KinematicsError, UR_JOINT_NAMES, UR5Kinematics

# Universal Robots' DH parameters for the UR5 (CB3): d, a, alpha per joint.
DH_D = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
DH_A = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
DH_ALPHA = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]


def dh_tool0_in_base(q):
    """tool0 in the robot's `base` frame from standard DH: T_i = Rz Tz Tx Rx."""
    T = np.eye(4)
    for theta, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct],
                          [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d],
                          [0, 0, 0, 1]])
    return T


# base_link is `base` turned by pi about z (the URDF's base_link-base_fixed_joint).
BASE_LINK_FROM_BASE = np.diag([-1.0, -1.0, 1.0, 1.0])


def quaternion_to_matrix(x, y, z, w):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope='module')
def kinematics():
    return UR5Kinematics()


def test_joint_names_and_limits_come_from_the_urdf(kinematics):
    limits = kinematics.limits
    assert limits.names == UR_JOINT_NAMES
    np.testing.assert_allclose(limits.upper, [2 * np.pi, 2 * np.pi, np.pi] + [2 * np.pi] * 3)
    np.testing.assert_allclose(limits.lower, -limits.upper)
    np.testing.assert_allclose(limits.velocity, [3.15, 3.15, 3.15, 3.2, 3.2, 3.2])


def test_zero_pose_matches_the_known_ur5_reach(kinematics):
    position, _ = kinematics.tool0_pose(np.zeros(6))
    # In `base`: x = a2 + a3, y = -(d4 + d6), z = d1 - d5; base_link flips x and y.
    np.testing.assert_allclose(position, [0.81725, 0.19145, -0.005491], atol=1e-6)


def test_fk_matches_dh_on_random_configurations(kinematics):
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(50, 6)):
        expected = BASE_LINK_FROM_BASE @ dh_tool0_in_base(q)
        position, quaternion = kinematics.tool0_pose(q)
        np.testing.assert_allclose(position, expected[:3, 3], atol=1e-6)
        np.testing.assert_allclose(quaternion_to_matrix(*quaternion), expected[:3, :3], atol=1e-6)


def test_missing_urdf_is_a_clear_error(tmp_path):
    with pytest.raises(KinematicsError, match='URDF not found'):
        UR5Kinematics(tmp_path / 'nope.urdf')
