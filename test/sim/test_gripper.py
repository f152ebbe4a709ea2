# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Gripper model: closing time, bad commands refused with the old command kept."""
import math

import pytest

from remem_vla_ros.sim.gripper import GripperCommandRejected, GripperConfig, GripperModel


def test_closes_in_the_configured_time():
    gripper = GripperModel(GripperConfig(closed_position_rad=0.8, closing_time_s=0.5))
    gripper.command([1.0])
    dt, t = 0.008, 0.0
    while gripper.position < 0.8 - 1e-12:
        gripper.update(dt)
        t += dt
    assert t == pytest.approx(0.5, abs=dt)
    gripper.update(dt)
    assert gripper.position == pytest.approx(0.8) and gripper.velocity == 0.0


@pytest.mark.parametrize('bad', [[], [0.5, 0.5], [math.nan], [math.inf], [-0.1], [1.5]])
def test_bad_commands_are_refused_and_the_old_one_stays(bad):
    gripper = GripperModel(GripperConfig())
    gripper.command([1.0])
    with pytest.raises(GripperCommandRejected):
        gripper.command(bad)
    assert gripper.rejected == 1
    assert gripper.target == pytest.approx(GripperConfig().closed_position_rad)
