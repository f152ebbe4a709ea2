# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""SimGraph's view of the scene: a task state of an earlier episode never counts as the new
one's (s36's ROS demo lost an episode that way: a state published just before the reset came
after its reply, and its clock, past the episode's length, ended the new episode at once)."""
import json

from std_msgs.msg import String

from remem_vla_ros.ros.sim_graph import SimGraph


def _state(episode_number: int, time_s: float) -> String:
    return String(data=json.dumps({'episode_number': episode_number, 'time_s': time_s}))


def test_a_state_of_the_episode_before_the_reset_is_dropped():
    graph = SimGraph('visual')          # not entered: no process starts, only the bookkeeping
    graph._on_state(_state(0, 0.5))     # the scene's own first episode
    graph._expect_new_episode()         # start_episode, before the scene's reset
    graph._on_state(_state(0, 0.6))     # published before the reset, arrives after it
    assert graph.states == [] and graph.scene_time() == 0.0
    graph._on_state(_state(1, 0.008))
    graph._on_state(_state(1, 0.04))
    graph._expect_new_episode()
    graph._on_state(_state(1, 12.21))   # the old episode's end, late
    graph._on_state(_state(2, 0.008))
    assert [s['episode_number'] for s in graph.states] == [2]
    assert graph.scene_time() == 0.008


def test_the_scene_own_first_episode_never_counts():
    """No state seen yet: the scene's episode 0 (before any reset) is still the old one."""
    graph = SimGraph('visual')
    graph._expect_new_episode()
    graph._on_state(_state(0, 3.0))
    assert graph.states == []
