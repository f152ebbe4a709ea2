# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Departure keyframes: the frames where the arm rests and the next chunk moves it.

Why they matter: once the arm moves, its joint state (and the arm in the images) says where it
is heading, so a policy that copies its own motion fits almost every frame without looking at
the scene. Only where the arm is at rest does the motion give nothing away: at the episode's
first frame, and wherever the operator paused before a decision (our simulated experts rest at
READY before every memory decision). Those frames are a few percent of a dataset, so their loss
barely moves the weights, and the policy learns to discard what only they need. Weighting
them up is the keyframe remedy of Wen et al. (2021, "Keyframe-focused visual imitation
learning") for this copycat problem; here a keyframe is found from the recorded state and
actions alone, so it works on teleoperation bags as on the simulator's demos.
"""
from __future__ import annotations

import numpy as np

from remem_vla_ros.data.chunks import chunk_indices

REST_SPEED = 2e-3    # rad per frame (0.02 rad/s at 10 Hz): below it on every joint, at rest
MIN_MOVE = 0.05      # rad: the chunk's last target is this far from the state on some joint
# rad: episodes of one task whose joint targets spread this far have parted ways. Above the
# spread the simulated demos' perturbations (0.03 rad) give before any decision (0.04-0.09).
PARTING_SPREAD = 0.15


def departure_keyframes(state: np.ndarray, action: np.ndarray, chunk_size: int,
                        joints: int = 6) -> np.ndarray:
    """(T,) bool: the arm is at rest at frame t (the state moved less than REST_SPEED on every
    joint since t - 1; frame 0 counts as at rest) and the action chunk from t ends more than
    MIN_MOVE from the state on some joint.

    :param state: (T, S) with the joint positions first; ``action``: (T, A) likewise.
    """
    if state.shape[0] != action.shape[0]:
        raise ValueError(f'state has {state.shape[0]} frames, action {action.shape[0]}')
    q = state[:, :joints]
    speed = np.abs(np.diff(q, axis=0, prepend=q[:1])).max(axis=1)
    last = chunk_indices(np.arange(len(q)), chunk_size, len(q))[:, -1]    # the chunk's end
    move = np.abs(action[last, :joints] - q).max(axis=1)
    return (speed < REST_SPEED) & (move > MIN_MOVE)


def keyframe_weights(state: np.ndarray, action: np.ndarray, chunk_size: int,
                     weight: float, follow: int = 0) -> np.ndarray:
    """(T,) float32 action-loss weights: ``weight`` at departure keyframes and at the ``follow``
    frames after each, 1 elsewhere.

    Why ``follow``: the chunk the policy starts a move with decides where the move goes, and a
    closed loop keeps following its own motion from there, so the first moments of the move
    are decision frames too, though the arm is no longer at rest. An offline fine-tune of the
    connector and head that weighted the rest frames and the first 1.5 s of the return made
    the return pad certain for two of three pads where the rest frames alone had not
    (BENCHMARKS.md, "twelfth attempt"). A full training run with ``follow=15`` did worse,
    though: 6 of 30 against 11 of 30, and 8 first picks lost ("thirteenth attempt"). It stays
    an option (default 0) so that the result can be reproduced.
    """
    if weight < 1:
        raise ValueError(f'keyframe weight must be >= 1 (1: uniform), got {weight}')
    if follow < 0:
        raise ValueError(f'keyframe follow must be >= 0 frames, got {follow}')
    keys = departure_keyframes(state, action, chunk_size)
    weighted = keys.copy()
    for lag in range(1, min(follow, len(keys) - 1) + 1):
        weighted[lag:] |= keys[:-lag]
    return np.where(weighted, np.float32(weight), np.float32(1.0)).astype(np.float32)


def first_parting(actions: list[np.ndarray], joints: int = 6,
                  spread: float = PARTING_SPREAD) -> int | None:
    """The first frame at which episodes of one task part ways: their joint targets at that
    frame spread (max minus min over the episodes) by more than ``spread`` rad on some joint.
    None when they do not within the shortest episode, or with fewer than two episodes.

    Why: start slots (data/streaming.py) show an episode's first frames again and again
    because that is where the scene alone says where to go. That holds when the first move is
    the decision (spatial: toward the block's pad from frame 1). Where every episode first
    makes the same move (long_horizon: 2 s home to READY while the cue shows), the decision is
    where they part, and start slots shorter than that never show it (BENCHMARKS.md, the
    forty-eighth attempt).

    :param actions: one (T_i, A) array per episode, the joint targets first.
    """
    if len(actions) < 2:
        return None
    length = min(len(a) for a in actions)
    targets = np.stack([a[:length, :joints] for a in actions])        # (E, T, joints)
    apart = (targets.max(axis=0) - targets.min(axis=0)).max(axis=1) > spread
    return int(np.argmax(apart)) if apart.any() else None
