# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The world's rules that no task test pins down on its own."""
import numpy as np
import pytest

from remem_vla_ros.sim.tasks import make_episode
from remem_vla_ros.sim.world import Block, DETENT_RADIUS, PUSH_RADIUS, TIP_OFFSET, World

UP = np.eye(3)          # tool0 pointing up: the fingertips TIP_OFFSET above it, simple to aim
DETENTS = ((0.52, -0.08), (0.52, 0.08))


def _tip_to(world: World, xyz, closed: bool = True) -> None:
    world.step(UP, np.asarray(xyz, dtype=float) - [0.0, 0.0, TIP_OFFSET], closed, 0.01)


def _crooked_push(world: World, drift_x: float) -> None:
    """A closed gripper pushes the block from y = -0.08 over the line, drifting ``drift_x`` in
    x on the way (the tip's path bent as a policy's is), then lifts clear."""
    start = np.array([0.52, -0.08 - PUSH_RADIUS - 0.02, 0.02])
    end = np.array([0.52 + drift_x, 0.08 - PUSH_RADIUS, 0.02])
    _tip_to(world, start + [0, 0, 0.1])
    for s in np.linspace(0.0, 1.0, 200):
        _tip_to(world, start + s * (end - start))
    _tip_to(world, end + [0, -0.01, 0.0])
    _tip_to(world, end + [0, -0.01, 0.1])


@pytest.mark.parametrize('detents', [DETENTS, ()])
def test_a_crooked_push_leaves_a_block_on_detents_exactly_on_one(detents):
    world = World(blocks=[Block('block', (0, 0, 0), np.array(DETENTS[0]), detents=detents)])
    _crooked_push(world, drift_x=-0.012)
    xy = world.block('block').xy
    if detents:
        np.testing.assert_array_equal(xy, DETENTS[1])
    else:     # the rule is what puts it there: without detents it rests off the notch
        assert 0.005 < abs(xy[0] - 0.52) < DETENT_RADIUS and xy[1] > 0.07


def test_a_block_left_far_from_every_detent_stays_where_it_is():
    world = World(blocks=[Block('block', (0, 0, 0), np.array([0.52, 0.0]), detents=DETENTS)])
    _tip_to(world, (0.3, 0.3, 0.3))
    np.testing.assert_array_equal(world.block('block').xy, [0.52, 0.0])


def test_the_episodic_block_rides_detents_on_both_sides_of_the_line():
    """Where the pushes leave it cannot count them (the task's premise, sim/tasks/episodic.py):
    its block settles on one of two notches, one either side of the line at y = 0."""
    block = make_episode('episodic', 0).world.block('block')
    detents = np.asarray(block.detents)
    np.testing.assert_array_equal(block.xy, detents[0])
    assert detents[0][1] < 0 < detents[1][1] and detents[0][0] == detents[1][0]
