# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla probe --decision-tick T``: is the start pad still there where the policy needs it?

The spatial task's return is the one decision only memory can make: the block stands at the
centre, the arm rests, and the pad it came from is seen no more. This feeds a checkpoint
perturbed expert episodes, teacher-forced (the policy's chunks are not executed; its memory
advances on the expert's frames and state, as in training), an equal number per start pad. At
tick T it asks, per stage of the model, whether a linear read-out names the start pad:

    chunk / frame memory state -> backbone rows at the chunk-memory, frame-memory and action
    queries (the connector's input) -> connector action features -> the action head's condition

Decodable means ridge regression on the stage's features, fitted on the other episodes, names
the pad of an episode held out (``held_out_accuracy``). Chance is 1/3. Where the accuracy drops
from one stage to the next, the pad is lost there. The perturbations (sim/perturbation.py, as
in the perturbed demos) make episodes of one pad differ, so a stage has to separate pads by
more than the episode-to-episode variation.

Last, the chunk itself: joint 0 at its end, per episode, for the same few noise seeds in every
episode, and the share of its variance that is within episodes (``noise_share``). Near 1, the
head picks its mode by the noise and ignores the episode.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

PADS = ('left', 'middle', 'right')
RIDGE = 10.0          # the ridge penalty on standardised features (a few features per episode)
NOISE_DRAWS = 4       # DDIM noise seeds per episode for the chunk at the decision tick


def held_out_accuracy(features: np.ndarray, labels: np.ndarray, ridge: float = RIDGE
                      ) -> float:
    """Accuracy on held-out episodes of a one-vs-rest ridge classifier with an intercept,
    leaving out one episode of every class at a time (fold j: the j-th of each class).

    Everything is fitted on the episodes kept: the standardisation of each feature (one
    constant over them becomes 0, so it says nothing) and the intercept. Two ways to get this
    wrong, both measured on pure noise (30 episodes of 200 features, 3 classes): centring over
    every episode leaks the held-out one (it is then minus the sum of the rest) and, with one
    episode fewer of its own class in the fit, names it 100 % of the time; leaving out one
    episode only, with the centring fixed, tilts the intercept against its class (23-30 %,
    and 0 % for a constant feature). Balanced folds keep noise and constants at chance.

    :param features: (N, F). :param labels: (N,) ints in [0, C), as many of each class.
    """
    x = np.asarray(features, dtype=np.float64).reshape(len(labels), -1)
    classes = int(labels.max()) + 1
    counts = np.bincount(labels, minlength=classes)
    if counts.min() != counts.max() or counts.min() < 2:
        raise ValueError(f'need as many episodes of every class, at least 2, got {counts}')
    fold = np.zeros(len(labels), dtype=int)
    for k in range(classes):
        fold[labels == k] = np.arange(counts[k])
    targets = np.eye(classes)[labels]
    right = 0
    for j in range(counts[0]):
        keep = fold != j
        mean, std = x[keep].mean(0), x[keep].std(0)
        std = np.where(std > 1e-12, std, np.inf)
        a, held = (x[keep] - mean) / std, (x[~keep] - mean) / std
        prior = targets[keep].mean(0)
        # The dual form: one equation per episode kept, however many features.
        weights = a.T @ np.linalg.solve(a @ a.T + ridge * np.eye(len(a)), targets[keep] - prior)
        right += int((np.argmax(held @ weights + prior, axis=1) == labels[~keep]).sum())
    return right / len(labels)


def noise_share(ends: np.ndarray) -> float:
    """(N episodes, D noise draws) -> the share of the variance that is within episodes.

    Each draw uses the same noise seed in every episode. 1: the chunk depends on the noise only
    (the head ignores what differs between the episodes); 0: on the episode only."""
    ends = np.asarray(ends, dtype=np.float64)
    total = ends.var()
    return float(ends.var(axis=1).mean() / total) if total > 0 else 0.0


def _teacher_frames(seed: int, pad: str, ticks: int, perturbation, kinematics, image_size: int,
                    camera_names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, str]:
    """The first ``ticks`` + 1 policy ticks (10 Hz) of one perturbed expert episode: images
    (T, V, S, S, 3) at the policy's size, states (T, 7) as bag2dataset writes them."""
    import torch

    from remem_vla_ros.model.heads import resize
    from remem_vla_ros.sim.evaluation import gripper_reading, POLICY_HZ, run_episode
    from remem_vla_ros.sim.perturbation import ATTEMPTS, Perturbations
    from remem_vla_ros.sim.tasks import make_episode
    from remem_vla_ros.sim.trajectory_controller import TrajectoryRejected

    def play(attempt: int):
        images, states = [], []
        gripper = gripper_reading()

        def observer(t: float, state, scene) -> None:
            closed = gripper(float(state.positions[6]))
            if len(states) <= ticks and t + 1e-9 >= len(states) / POLICY_HZ:
                frames = scene.frames()
                views = torch.from_numpy(np.stack([frames[c] for c in camera_names]))
                images.append(resize(views[None], image_size)[0].numpy())
                states.append(np.append(state.positions[:6], closed))

        outcome = run_episode('spatial', seed, 'expert', {'start_pad': pad},
                              kinematics=kinematics, observer=observer,
                              perturbations=Perturbations(perturbation, np.random.default_rng(
                                  [seed, attempt, 2])))
        return images, states, outcome

    # Perturbations too fast for the arm are redrawn, as gen-demos --mode fast does.
    for attempt in range(ATTEMPTS):
        try:
            images, states, outcome = play(attempt)
            break
        except TrajectoryRejected:
            if attempt == ATTEMPTS - 1:
                raise
    if len(states) <= ticks:
        raise ValueError(f'decision tick {ticks} is past the episode ({len(states)} ticks, '
                         f'{outcome.duration_s:.1f} s)')
    instruction = make_episode('spatial', seed, start_pad=pad).instruction
    return np.stack(images), np.stack(states).astype(np.float32), instruction


def readout_probe(checkpoint: str, tick: int = 135, per_pad: int = 20, seed: int = 100_000,
                  progress: bool = True) -> dict[str, Any]:
    """Per stage, the held-out accuracy of naming the start pad at ``tick``."""
    import torch
    from tqdm import tqdm

    from remem_vla_ros.model.checkpoint import load_checkpoint
    from remem_vla_ros.sim.perturbation import Perturbation
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

    if tick < 0 or per_pad < 2:
        raise ValueError(f'need tick >= 0 and at least 2 episodes per pad, got tick {tick}, '
                         f'{per_pad} per pad')
    policy, info = load_checkpoint(checkpoint)
    config = policy.config
    kinematics = UR5Kinematics()
    # Every episode has its own seed, so its own perturbations: episodes of one fold (one
    # per pad) sharing their draws would let the read-out compare pads at equal perturbation.
    episodes = [(seed + len(PADS) * i + k, pad) for i in range(per_pad)
                for k, pad in enumerate(PADS)]
    images, states, instructions = [], [], []
    for episode_seed, pad in tqdm(episodes, desc='expert episodes', disable=not progress):
        i, s, text = _teacher_frames(episode_seed, pad, tick, Perturbation(), kinematics,
                                     config.image_size, config.camera_names)
        images.append(i)
        states.append(s)
        instructions.append(text)
    images = torch.from_numpy(np.stack(images))             # (N, T, V, S, S, 3)
    states = torch.from_numpy(np.stack(states))             # (N, T, 7)
    labels = np.array([PADS.index(pad) for _, pad in episodes])
    memory = policy.initial_memory(len(episodes))
    for t in tqdm(range(tick), desc='teacher-forced ticks', disable=not progress):
        observation = {'images': images[:, t], 'instructions': instructions,
                       'state': states[:, t]}
        _, memory, _ = policy.sample_actions(observation, memory, steps=1)   # chunk unused
    observation = {'images': images[:, tick], 'instructions': instructions,
                   'state': states[:, tick]}
    trace = policy.trace(observation, memory)
    bounds = np.cumsum((0, *policy.group_sizes))             # action, hindsight, frame, chunk
    rows = trace['backbone']
    stages = {
        'frame_memory_state': memory.frame, 'chunk_memory_state': memory.chunk,
        'backbone_frame_memory_rows': rows[:, bounds[2]:bounds[3]],
        'backbone_chunk_memory_rows': rows[:, bounds[3]:bounds[4]],
        'backbone_action_rows': rows[:, bounds[0]:bounds[1]],
        'connector_action_features': trace['action_features'],
        'action_condition': trace['condition']}
    accuracy = {name: (round(held_out_accuracy(x.flatten(1).numpy(), labels), 3)
                       if x.numel() else None) for name, x in stages.items()}
    # The chunk itself: joint 0 at its last step, per episode, for the same noise seeds.
    ends = np.array([[float(policy.decode_chunk(
        trace['condition'][i:i + 1], states[i:i + 1, tick],
        torch.Generator().manual_seed(d))[0, -1, 0]) for d in range(NOISE_DRAWS)]
        for i in range(len(episodes))])
    return {'checkpoint': str(checkpoint), 'tick': tick, 'time_s': round(tick / info.fps, 2),
            'episodes': len(episodes), 'seeds': [seed, seed + len(episodes) - 1],
            'chance': round(1 / len(PADS), 3),
            # A blind stage's accuracy scatters about chance by this (binomial) much.
            'chance_standard_error': round(math.sqrt(2 / 9 / len(episodes)), 3),
            'ridge': RIDGE,
            'pad_held_out_accuracy': accuracy,
            'chunk_end_joint0': {
                'noise_draws': NOISE_DRAWS,
                'noise_share_of_variance': round(noise_share(ends), 3),
                'mean_per_pad': {pad: round(float(ends[labels == k].mean()), 3)
                                 for k, pad in enumerate(PADS)}}}
