# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Departure keyframes: at rest now, and the coming chunk moves the arm."""
import numpy as np
import pytest

from remem_vla_ros.data.keyframes import departure_keyframes, first_parting, keyframe_weights


def rest_move_rest(speed=0.02):
    """Joint 0 rests for frames 0-9, moves ``speed`` rad a frame over 10-29, rests at 30-49;
    the action at t is the state at t + 1 (the next target)."""
    t = np.arange(51)
    q0 = np.clip(t - 9, 0, 20) * speed
    state = np.zeros((51, 7), np.float32)
    state[:, 0] = q0
    state[:, 6] = (t > 25)             # the gripper is not a joint: it never counts as motion
    return state[:-1], state[1:]


def test_rest_frames_before_a_move_within_the_chunk_are_keyframes():
    state, action = rest_move_rest()
    keys = departure_keyframes(state, action, chunk_size=10)
    # At t the chunk's last target is state[t + 10]: past 0.05 rad once t + 10 - 9 >= 3.
    assert np.flatnonzero(keys).tolist() == list(range(2, 10))


def test_moving_and_final_rest_frames_are_not_keyframes():
    state, action = rest_move_rest(speed=0.02)
    keys = departure_keyframes(state, action, chunk_size=30)
    assert keys[:10].all()                  # every rest frame sees the move within 30 steps
    assert not keys[10:].any()              # moving (0.02 rad/frame), then resting for good


def test_weights_are_the_weight_at_keyframes_and_one_elsewhere():
    state, action = rest_move_rest()
    w = keyframe_weights(state, action, 10, weight=4.0)
    assert w.dtype == np.float32 and set(w[2:10]) == {4.0} and set(w[10:]) | set(w[:2]) == {1.0}
    assert np.all(keyframe_weights(state, action, 10, weight=1.0) == 1.0)


def test_follow_weights_the_first_frames_of_the_move_too():
    state, action = rest_move_rest()
    w = keyframe_weights(state, action, 10, weight=4.0, follow=5)
    # Keyframes 2-9, then the move's first 5 frames (10-14); the rest of the move and the final
    # rest keep weight 1.
    assert np.flatnonzero(w == 4.0).tolist() == list(range(2, 15))
    assert set(w[15:]) | set(w[:2]) == {1.0}
    # A follow longer than the episode weights everything after the first keyframe, no more.
    assert np.flatnonzero(keyframe_weights(state, action, 10, 4.0, follow=500) == 4.0).tolist() \
        == list(range(2, 50))


def test_first_parting_is_where_the_episodes_joint_targets_spread():
    base = np.zeros((30, 7), np.float32)
    apart = [base.copy() for _ in range(3)]
    for i, a in enumerate(apart):
        a[:, 6] = i                          # the gripper is not a joint: it never parts them
        a[12:, 1] = 0.1 * i                  # 0.2 rad apart from frame 12 on
        a[:12, 0] = 0.05 * i                 # 0.1 rad apart before: under the spread
    assert first_parting(apart) == 12
    assert first_parting(apart, spread=0.05) == 0             # 0.1 rad apart counts at 0.05
    assert first_parting([base, base]) is None                # never apart
    assert first_parting([apart[2]]) is None                  # one episode parts with none
    assert first_parting([apart[0], apart[2][:12]]) is None   # apart only past the shortest


def test_bad_inputs_are_clear_errors():
    state, action = rest_move_rest()
    with pytest.raises(ValueError, match='must be >= 1'):
        keyframe_weights(state, action, 10, weight=0.5)
    with pytest.raises(ValueError, match='follow must be >= 0 frames, got -1'):
        keyframe_weights(state, action, 10, weight=2.0, follow=-1)
    with pytest.raises(ValueError, match='50 frames, action 49'):
        departure_keyframes(state, action[:-1], 10)
