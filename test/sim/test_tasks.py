# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated world: the expert solves the task, memoryless play is at chance, rendering is
deterministic and shows what the task needs."""
import math

import numpy as np
import pytest

from remem_vla_ros.sim.render import THIRD_PERSON, render, wrist_camera
from remem_vla_ros.sim.tasks import (CHANCE, Expert, HOME, make_episode, memoryless_return,
                                     run_expert)
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics


@pytest.fixture(scope='module')
def kinematics():
    return UR5Kinematics()


def test_the_expert_solves_every_start(kinematics):
    outcomes = [run_expert(make_episode('spatial', s, start_pad=p), kinematics)
                for s, p in enumerate(['left', 'middle', 'right'] * 3)]
    assert all(outcomes)


def test_memoryless_play_is_at_chance(kinematics):
    rng = np.random.default_rng(0)
    n = 60
    wins = 0
    for seed in range(n):
        episode = make_episode('spatial', seed)
        memoryless_return(episode, rng)
        wins += run_expert(episode, kinematics)
    rate, chance = wins / n, CHANCE['spatial']
    # Within 3 standard errors of 1/3 (and far from the expert's 100 %).
    assert abs(rate - chance) < 3 * math.sqrt(chance * (1 - chance) / n), rate


def test_ik_reaches_every_waypoint_on_one_branch(kinematics):
    expert = Expert(make_episode('spatial', 0, start_pad='left'), kinematics)
    qs = np.array([q for _, q, _ in expert.keyframes])
    assert np.abs(np.diff(qs, axis=0)).max() < 1.5      # no branch flips between waypoints
    np.testing.assert_allclose(qs[0], HOME)


def test_rendering_is_deterministic_and_shows_the_block(kinematics):
    def frames(seed):
        episode = make_episode('spatial', seed, start_pad='left')
        rotation, position = kinematics.tool0_transform(HOME)
        episode.world.step(rotation, position, False, 0.1)
        return (render(episode.world, THIRD_PERSON, kinematics.link_points(HOME)),
                render(episode.world, wrist_camera(rotation, position)))
    a, b = frames(3), frames(3)
    assert a[0].shape == (256, 256, 3) and a[0].dtype == np.uint8
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    # The block (blue) is visible in the third-person view; the start pads differ in pixels.
    blue = (a[0][..., 2] > 180) & (a[0][..., 0] < 80)
    assert blue.sum() > 20
    other = make_episode('spatial', 3, start_pad='right')
    rotation, position = kinematics.tool0_transform(HOME)
    other.world.step(rotation, position, False, 0.1)
    assert not np.array_equal(render(other.world, THIRD_PERSON), render(
        make_episode('spatial', 3, start_pad='left').world, THIRD_PERSON))


def test_bad_task_options_are_clear_errors():
    with pytest.raises(ValueError, match='unknown task'):
        make_episode('juggling', 0)
    with pytest.raises(ValueError, match='start_pad must be one of'):
        make_episode('spatial', 0, start_pad='top')
