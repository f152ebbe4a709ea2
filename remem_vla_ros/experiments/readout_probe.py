# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla probe --decision-tick T``: is what memory holds still there where it is needed?

Each probed task has one decision only memory can make. Spatial: the return, when the block
stands at the centre, the arm rests, and the pad it came from is seen no more (``start_pad``,
tick 135). Visual: the touch, when the arm rests at READY and the cue light is dark (``cue``,
tick 47); the block to touch is the cue's colour in the slots' order, which the frame still
shows, so the probe also reads the cued block's ``slot``: what the chunk must combine from
memory and the frame, and ``left_block``, the left slot's colour, which only the frame shows. A
stage that names the cue and the left block but not the slot has both halves of the lookup and
does not combine them. (Not tick 50: the arm leaves READY then, and the state's first
millimetres of the move name the slot without any memory.) With the block order fixed
(``--task-option order=...``, as checkpoints/tiny-memory-visual was trained) there is no lookup:
the cue is the one label, the episodes take turns over it, and the slot follows from it.
Long-horizon: the touch at the end, when the go light has come on and the arm still rests at
READY (tick 533 of the default 60 s), 51 s after the cue light went dark; the probe reads the
cue, which the touch's chunk goes by (with the block order fixed, as the ablation trains it),
and the start pad, needed last at the return over 30 s before. Sequential: at any tick up to
the third decision (the expert leaves READY at ticks 20, 65 and 110 with the default 0.5 s
rests), ``next_button``, the button of the decision at or after the tick, and after the first
decision also ``previous_button``, the one of the decision before. The instruction names the
whole order, so a stage that sees it can name both; what memory must add is how many presses are
done, and that is the same in every episode at one tick (the probes at the three decision ticks
differ in it). So the accuracies say little here; the telling number is the chunk's joint 0 by
``next_button``: whether the head turns to the button to press, and whether by the episode or by
the noise. (The signal shares of the two labels are not: a checkpoint that wins 93 % had its
condition louder in ``previous_button`` than ``next_button`` at the second decision;
BENCHMARKS.md, thirty-seventh attempt.)

This feeds a checkpoint perturbed expert episodes, teacher-forced (the policy's chunks are not
executed; its memory advances on the expert's frames and state, as in training), an equal
number per answer. At tick T it asks, per label and stage of the model, whether a
linear read-out names the label:

    chunk / frame memory state -> backbone rows at the chunk-memory, frame-memory and action
    queries (the connector's input) -> connector action features -> the action head's condition
                                    (and -> connector hindsight features, POP's input)

Decodable means ridge regression on the stage's features, fitted on the other episodes, names
the label of an episode held out (``held_out_accuracy``). Chance is 1/3. Where the accuracy
drops from one stage to the next, the label is lost there. How loud the label is at a stage is
``signal_share``, the share of its raw variance between the label's classes: a label can be
decodable and still be a whisper the next layer does not hear; and ``signal_contrast``, how far
apart the classes lie against the size of the feature vectors themselves (rows that are one
large vector plus a sliver give every label a small contrast, whatever its share). The
perturbations (sim/perturbation.py, as in the perturbed demos) make episodes of one answer
differ, so a stage has to separate answers by more than the episode-to-episode variation.

Last, the chunk itself: joint 0 (the base, which turns the arm to a pad or slot) at its end,
per episode, for the same few noise seeds in every episode, and the share of its variance that
is within episodes (``noise_share``). Near 1, the head picks its mode by the noise and ignores
the episode.

With ``closed_loop`` > 0 it also runs that many closed-loop episodes of the checkpoint (fast
mode, the evaluation's seeds) and takes the same stages at tick T of the policy's own history.
Per label and stage: how often the read-out fitted on all the teacher-forced episodes names
the label of a closed-loop one, and how far the closed-loop features lie from the
teacher-forced centroid of their label (``drift``, in units of the distance between the
centroids). A policy trained on the demos' histories meets its own in closed loop; where its
features leave the demos' cloud, what the head learned there does not apply.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from remem_vla_ros.sim.tasks.common import COLORS, PAUSE_S

PADS = ('left', 'middle', 'right')
SLOTS = ('left', 'middle', 'right')            # the visual task's slots, SLOT_XY's order
RIDGE = 10.0          # the ridge penalty on standardised features (a few features per episode)
NOISE_DRAWS = 4       # DDIM noise seeds per episode for the chunk at the decision tick


@dataclass(frozen=True)
class ProbedTask:
    """A task the probe reads: its labels (three values each) and how to pick its episodes;
    one subclass per task.

    ``labels[0]`` is the answer memory carries; the last label is what the decision's chunk
    goes to (the same one for spatial), the one ``chunk_end_joint0`` is averaged by. A label
    between them is one the decision also needs (visual: what the frame shows)."""
    labels: tuple[str, ...]
    values: tuple[tuple[str, ...], ...]      # per label, its values (the read-out's classes)
    balanced: tuple[str, ...]                # the task options ``episode`` sets

    def with_options(self, options: dict[str, Any], tick: int = 0) -> ProbedTask:
        """The task as its episodes are played with ``options`` and probed at ``tick``."""
        return self

    def episode(self, index: int, seed: int) -> tuple[int, dict[str, str]]:
        """The ``index``-th probe episode: its seed and the task options it is forced to, in
        turns over the values of the first and last label (so each of their classes is as
        frequent; a label between them is scored on a balanced subset)."""
        raise NotImplementedError

    def label_values(self, info: dict[str, Any]) -> dict[str, str]:
        """The episode's value of every label."""
        raise NotImplementedError

    def classes(self, infos: list[dict[str, Any]]) -> dict[str, np.ndarray]:
        """Per label, the episodes' class indices (N,)."""
        values = [self.label_values(info) for info in infos]
        return {label: np.array([choices.index(v[label]) for v in values])
                for label, choices in zip(self.labels, self.values)}


@dataclass(frozen=True)
class SpatialProbe(ProbedTask):
    """The start pad, which the block is put back on."""

    def episode(self, index: int, seed: int) -> tuple[int, dict[str, str]]:
        return seed + index, {'start_pad': PADS[index % 3]}

    def label_values(self, info: dict[str, Any]) -> dict[str, str]:
        return {'start_pad': info['start_pad']}


@dataclass(frozen=True)
class VisualProbe(ProbedTask):
    """The cue, the left block's colour and the slot of the cue's block, with the block order
    drawn per episode."""

    def with_options(self, options: dict[str, Any], tick: int = 0) -> ProbedTask:
        """With its block order fixed it reads the cue only (the left block never changes,
        the slot follows from the cue), and its episodes take turns over the cue alone."""
        if 'order' in options:
            return VisualFixedOrderProbe(('cue',), (tuple(COLORS),), ('cue',))
        return self

    def episode(self, index: int, seed: int) -> tuple[int, dict[str, str]]:
        # The cue takes turns, and the cue's slot turns with the round, so both labels are
        # balanced; of the two orders that put the cue there, the round picks one.
        k, rounds = index % 3, index // 3
        cue, slot = tuple(COLORS)[k], (rounds + k) % 3
        others = [c for c in COLORS if c != cue]
        if (rounds // 3) % 2:
            others.reverse()
        order = others[:slot] + [cue] + others[slot:]
        return seed + index, {'cue': cue, 'order': ','.join(order)}

    def label_values(self, info: dict[str, Any]) -> dict[str, str]:
        order = info['order'].split(',')
        return {'cue': info['cue'], 'left_block': order[0],
                'slot': SLOTS[order.index(info['cue'])]}


@dataclass(frozen=True)
class VisualFixedOrderProbe(ProbedTask):
    """Visual with every episode's block order the same: the cue alone names the slot."""

    def episode(self, index: int, seed: int) -> tuple[int, dict[str, str]]:
        return seed + index, {'cue': tuple(COLORS)[index % 3]}

    def label_values(self, info: dict[str, Any]) -> dict[str, str]:
        return {'cue': info['cue']}


@dataclass(frozen=True)
class LongHorizonProbe(ProbedTask):
    """The start pad and the cue, both balanced. The touch's chunk goes by the cue: with the
    block order fixed (``--task-option order=...``, as the ablation trains it) the cue names the
    block; with the order drawn by the seed, its slot varies within a cue's episodes."""

    def episode(self, index: int, seed: int) -> tuple[int, dict[str, str]]:
        # The cue takes turns; the pad turns with the round too, so every pad is as frequent
        # (any number of rounds) and the two labels are not one another's.
        k, rounds = index % 3, index // 3
        return seed + index, {'cue': tuple(COLORS)[k], 'start_pad': PADS[(k + rounds) % 3]}

    def label_values(self, info: dict[str, Any]) -> dict[str, str]:
        return {'start_pad': info['start_pad'], 'cue': info['cue']}


@dataclass(frozen=True)
class SequentialProbe(ProbedTask):
    """The button of the decision at or after the tick probed, and the one before it (none up
    to the first decision). The instruction names the whole order, so both are functions of
    it; memory must say how far along the order the episode is."""
    presses_done: int = 0                    # before the tick probed

    def with_options(self, options: dict[str, Any], tick: int = 0) -> ProbedTask:
        """:raises ValueError: a tick past the third decision (nothing is left to decide)."""
        from remem_vla_ros.sim.evaluation import POLICY_HZ
        from remem_vla_ros.sim.tasks.sequential import decision_times_s
        decisions = [round(t * POLICY_HZ)
                     for t in decision_times_s(float(options.get('pause_s', PAUSE_S)))]
        done = sum(d < tick for d in decisions)
        if done == len(decisions):
            raise ValueError(f'sequential\'s last decision is at tick {decisions[-1]} '
                             f'(decisions at {", ".join(map(str, decisions))}): nothing '
                             f'is left to decide at tick {tick}')
        labels = ('previous_button', 'next_button') if done else ('next_button',)
        return replace(self, labels=labels, values=(tuple(COLORS),) * len(labels),
                       presses_done=done)

    def episode(self, index: int, seed: int) -> tuple[int, dict[str, str]]:
        # The next button takes turns; of the two others, the one pressed before it turns
        # with the round and the answer, so it is as balanced (any number of rounds).
        k, rounds, done = index % 3, index // 3, self.presses_done
        following = tuple(COLORS)[k]
        others = [c for c in COLORS if c != following]
        before = others.pop((rounds + k) % 2)
        order = [*others[:max(0, done - 1)], *([before] if done else []), following,
                 *others[max(0, done - 1):], *([] if done else [before])]
        return seed + index, {'order': ','.join(order)}

    def label_values(self, info: dict[str, Any]) -> dict[str, str]:
        order, done = info['order'].split(','), self.presses_done
        return {'next_button': order[done], **({'previous_button': order[done - 1]}
                                                if done else {})}


PROBED: dict[str, ProbedTask] = {
    'spatial': SpatialProbe(('start_pad',), (PADS,), ('start_pad',)),   # tick 135
    # The left block's colour: with the cue it names the slot (the two others follow from it
    # and the order's remaining colour), and only the frame shows it.
    'visual': VisualProbe(('cue', 'left_block', 'slot'), (tuple(COLORS), tuple(COLORS), SLOTS),
                          ('cue', 'order')),                                          # 47
    # The touch at the go light (tick 533 of the default 60 s), 51 s after the cue went dark;
    # the start pad, the spatial half's, was needed last at the return, over 30 s before.
    'long_horizon': LongHorizonProbe(('start_pad', 'cue'), (PADS, tuple(COLORS)),
                                     ('cue', 'start_pad')),
    # Labelled by the tick probed: SequentialProbe.with_options.
    'sequential': SequentialProbe(('next_button',), (tuple(COLORS),), ('order',)),
}


def balanced_subset(labels: np.ndarray, classes: int = 3) -> np.ndarray:
    """Indices of the first min-count episodes of every class, in episode order: the largest
    subset ``held_out_accuracy`` can score when a label's classes are not equally frequent
    (visual's ``left_block``; the episodes balance the cue and its slot only)."""
    least = np.bincount(labels, minlength=classes).min()
    keep = np.concatenate([np.flatnonzero(labels == k)[:least] for k in range(classes)])
    return np.sort(keep)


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
    right = 0
    for j in range(counts[0]):
        keep = fold != j
        name = fit_read_out(x[keep], labels[keep], classes, ridge)
        right += int((name(x[~keep]) == labels[~keep]).sum())
    return right / len(labels)


def signal_share(features: np.ndarray, labels: np.ndarray) -> float:
    """The share of the features' raw (unstandardised) variance that lies between the
    label's class means: how loud the label is at a stage, where ``held_out_accuracy``, on
    standardised features, says only whether it is there. A label in one direction of 0.3 %
    of the variance is named perfectly by the read-out and is still buried for the next
    layer. 1: the classes are points; a label with no signal scores about
    (C - 1) / (N - 1), or less where the big directions are balanced over its classes.

    :param features: (N, F). :param labels: (N,) ints.
    """
    x = np.asarray(features, dtype=np.float64).reshape(len(labels), -1)
    total = x.var(0).sum()
    return float(_between_class_variance(x, labels) / total) if total > 0 else 0.0


def signal_contrast(features: np.ndarray, labels: np.ndarray) -> float:
    """How far apart the label's class means lie against the size of the feature vectors
    themselves: sqrt(between-class variance / mean squared norm). ``signal_share`` is
    relative to how much episodes differ at all; where every episode's features are one
    large vector plus a sliver (the tiny backbone's rows), a label can hold most of that
    sliver and still be 0.3 % of the vector, which a per-token LayerNorm'd layer sees as
    almost nothing. 0: no class differs; 1: the class means differ by the vectors' size.

    :param features: (N, F). :param labels: (N,) ints.
    """
    x = np.asarray(features, dtype=np.float64).reshape(len(labels), -1)
    size = np.square(x).sum(1).mean()
    return float(np.sqrt(_between_class_variance(x, labels) / size)) if size > 0 else 0.0


def _between_class_variance(x: np.ndarray, labels: np.ndarray) -> float:
    """(N, F) features -> the summed variance of the class means about the overall mean,
    each class weighted by its share of the episodes."""
    mean = x.mean(0)
    return float(sum((labels == k).mean() * np.square(x[labels == k].mean(0) - mean).sum()
                     for k in np.unique(labels)))


def fit_read_out(features: np.ndarray, labels: np.ndarray, classes: int,
                 ridge: float = RIDGE) -> Callable[[np.ndarray], np.ndarray]:
    """A one-vs-rest ridge classifier with an intercept, fitted on (N, F) ``features``: the
    standardisation of each feature is the fit set's (a constant one becomes 0). :return: a
    function from (M, F) features to (M,) class indices."""
    x = np.asarray(features, dtype=np.float64).reshape(len(labels), -1)
    mean, std = x.mean(0), x.std(0)
    std = np.where(std > 1e-12, std, np.inf)
    a = (x - mean) / std
    targets = np.eye(classes)[labels]
    prior = targets.mean(0)
    # The dual form: one equation per episode, however many features.
    weights = a.T @ np.linalg.solve(a @ a.T + ridge * np.eye(len(a)), targets - prior)

    def name(other: np.ndarray) -> np.ndarray:
        held = (np.asarray(other, dtype=np.float64).reshape(len(other), -1) - mean) / std
        return np.argmax(held @ weights + prior, axis=1)
    return name


def drift(teacher: np.ndarray, teacher_labels: np.ndarray, closed: np.ndarray,
          closed_labels: np.ndarray, classes: int = 3) -> dict[str, float | None]:
    """How far closed-loop features lie from the teacher-forced ones of their pad.

    Distances are Euclidean, unstandardised, in units of the mean distance between the
    teacher-forced pad centroids (``between``):
    ``teacher_forced``: a teacher-forced episode's mean distance to its pad's centroid (its own
    spread); ``closed_loop``: the same for the closed-loop episodes, to the teacher-forced
    centroid of their pad; ``shift``: how far the closed-loop mean is from the teacher-forced
    mean; ``closed_loop_between``: the distance between the closed-loop pad centroids (None
    unless every pad has a closed-loop episode). 0 / 0 / 0 / 1: the closed loop looks like
    the teacher-forced episodes."""
    x = np.asarray(teacher, dtype=np.float64).reshape(len(teacher_labels), -1)
    y = np.asarray(closed, dtype=np.float64).reshape(len(closed_labels), -1)
    centroids = np.stack([x[teacher_labels == k].mean(0) for k in range(classes)])

    def mean_between(c: np.ndarray) -> float:
        return float(np.mean([np.linalg.norm(c[i] - c[j]) for i in range(classes)
                              for j in range(i)]))

    between = mean_between(centroids)
    if between <= 1e-12:
        return {'teacher_forced': None, 'closed_loop': None, 'shift': None,
                'closed_loop_between': None}

    def spread(z: np.ndarray, labels: np.ndarray) -> float:
        return float(np.linalg.norm(z - centroids[labels], axis=1).mean()) / between

    present = all((closed_labels == k).any() for k in range(classes))
    return {'teacher_forced': round(spread(x, teacher_labels), 3),
            'closed_loop': round(spread(y, closed_labels), 3),
            'shift': round(float(np.linalg.norm(y.mean(0) - x.mean(0))) / between, 3),
            'closed_loop_between': round(mean_between(np.stack(
                [y[closed_labels == k].mean(0) for k in range(classes)])) / between, 3)
            if present else None}


def noise_share(ends: np.ndarray) -> float:
    """(N episodes, D noise draws) -> the share of the variance that is within episodes.

    Each draw uses the same noise seed in every episode. 1: the chunk depends on the noise only
    (the head ignores what differs between the episodes); 0: on the episode only."""
    ends = np.asarray(ends, dtype=np.float64)
    total = ends.var()
    return float(ends.var(axis=1).mean() / total) if total > 0 else 0.0


def _teacher_frames(task: str, seed: int, options: dict[str, str], ticks: int, perturbation,
                    kinematics, image_size: int, camera_names: tuple[str, ...],
                    ahead: int = 0) -> tuple[np.ndarray, np.ndarray, str]:
    """The first ``ticks`` + 1 policy ticks (10 Hz) of one perturbed expert episode: images
    (T, V, S, S, 3) at the policy's size, states (T + ``ahead``, 7) as bag2dataset writes
    them, ``ahead`` ticks further than the images (the state the demo reached by the end of
    the chunk planned at the last tick; past the episode's end, its last state)."""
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
            if len(states) <= ticks + ahead and t + 1e-9 >= len(states) / POLICY_HZ:
                if len(images) <= ticks:
                    frames = scene.frames()
                    views = torch.from_numpy(np.stack([frames[c] for c in camera_names]))
                    images.append(resize(views[None], image_size)[0].numpy())
                states.append(np.append(state.positions[:6], closed))

        outcome = run_episode(task, seed, 'expert', options, kinematics=kinematics,
                              observer=observer,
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
    if len(images) <= ticks:
        raise ValueError(f'decision tick {ticks} is past the episode ({len(images)} ticks, '
                         f'{outcome.duration_s:.1f} s)')
    states += [states[-1]] * (ticks + ahead + 1 - len(states))
    instruction = make_episode(task, seed, **options).instruction
    return np.stack(images), np.stack(states).astype(np.float32), instruction


def readout_probe(checkpoint: str, tick: int = 135, per_answer: int = 20, seed: int = 100_000,
                  progress: bool = True, closed_loop: int = 0,
                  closed_loop_seed: int = 100_000, execute_ticks: int | None = None,
                  ddim_steps: int = 0, task: str = 'spatial',
                  options: dict[str, Any] | None = None,
                  curve_ticks: tuple[int, ...] = ()) -> dict[str, Any]:
    """Per label and stage, the held-out accuracy of naming the label at ``tick``; with
    ``closed_loop`` > 0, the same stages in that many closed-loop episodes (seeds from
    ``closed_loop_seed``; ``execute_ticks`` and ``ddim_steps`` as ``remem-vla eval`` takes them,
    0 DDIM steps: the checkpoint's) against the teacher-forced ones. The teacher-forced chunk
    (``chunk_end_joint0``) is sampled with ``ddim_steps`` too: 5 steps and the checkpoint's 20
    can disagree on when the arm leaves READY (BENCHMARKS.md, thirty-seventh attempt).

    :param task: one of ``PROBED``; ``per_answer`` episodes of each answer.
    :param options: task options every episode is played with, teacher-forced and closed
        loop (visual ``{'cue_s': 10.0}``: the light on through the decision), other than the
        ones the probe balances its labels with (visual ``order`` fixes the block order:
        ``VisualProbe.with_options``).
    :param curve_ticks: earlier ticks (< ``tick``) at which the same read-outs are taken on the
        way, into ``report['curve']``: how long each label lasts in each stage (memory that
        names a label when it is written and loses it before the decision)."""
    import torch
    from tqdm import tqdm

    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.sim.perturbation import Perturbation
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

    if task not in PROBED:
        raise ValueError(f'the read-out probe knows the tasks {", ".join(PROBED)}, not {task!r}')
    task_options = dict(options or {})
    probed = PROBED[task].with_options(task_options, tick)
    forced = sorted(set(task_options) & set(probed.balanced))
    if forced:
        raise ValueError(f'the probe sets {task}\'s {", ".join(probed.balanced)} itself, '
                         f'to balance its labels: drop the task option(s) {", ".join(forced)}')
    if tick < 0 or per_answer < 2:
        raise ValueError(f'need tick >= 0 and at least 2 episodes per answer, got tick {tick}, '
                         f'{per_answer} per answer')
    if closed_loop < 0:
        raise ValueError(f'closed_loop must be >= 0 episodes, got {closed_loop}')
    curve_ticks = tuple(sorted(set(curve_ticks)))
    if curve_ticks and not 0 <= curve_ticks[0] <= curve_ticks[-1] < tick:
        raise ValueError(f'curve ticks must lie in [0, {tick}) (before the decision tick), got '
                         f'{", ".join(map(str, curve_ticks))}')
    runner = PolicyRunner(checkpoint, ddim_steps=ddim_steps)
    policy, info = runner.policy, runner.info
    config = policy.config
    kinematics = UR5Kinematics()
    # Every episode has its own seed, so its own perturbations: episodes of one fold (one
    # per answer) sharing their draws would let the read-out compare answers at equal
    # perturbation.
    episodes = [(s, {**task_options, **o})
                for s, o in (probed.episode(i, seed) for i in range(3 * per_answer))]
    images, states, instructions = [], [], []
    for episode_seed, episode_options in tqdm(episodes, desc='expert episodes',
                                              disable=not progress):
        i, s, text = _teacher_frames(task, episode_seed, episode_options, tick, Perturbation(),
                                     kinematics, config.image_size, config.camera_names,
                                     ahead=config.action_head.chunk_size)
        images.append(i)
        states.append(s)
        instructions.append(text)
    images = torch.from_numpy(np.stack(images))             # (N, T, V, S, S, 3)
    states = torch.from_numpy(np.stack(states))             # (N, T, 7)
    labels = probed.classes([_episode_info(task, s, o) for s, o in episodes])
    scored = {label: balanced_subset(classes) for label, classes in labels.items()}

    def per_stage(stages, measure, digits: int) -> dict[str, dict[str, float | None]]:
        # Fewer than 2 per class (a few probe episodes): that label is not scored.
        return {label: {name: (round(measure(x[kept], labels[label][kept]), digits)
                               if x.size and len(kept) >= 6 else None)
                        for name, x in stages.items()}
                for label, kept in scored.items()}
    curve = []
    memory = policy.initial_memory(len(episodes))
    for t in tqdm(range(tick), desc='teacher-forced ticks', disable=not progress):
        observation = {'images': images[:, t], 'instructions': instructions,
                       'state': states[:, t]}
        if t in curve_ticks:
            passing, features = _stages(policy, observation, memory)
            curve.append((per_stage(features, held_out_accuracy, 3),
                          per_stage(features, signal_share, 4)))
            memory = passing['next_memory']       # the trace took this tick's step
            continue
        memory = policy.advance_memory(observation['images'], instructions, memory)
    observation = {'images': images[:, tick], 'instructions': instructions,
                   'state': states[:, tick]}
    trace, stages = _stages(policy, observation, memory)
    accuracy = per_stage(stages, held_out_accuracy, 3)
    share = per_stage(stages, signal_share, 4)
    contrast = per_stage(stages, signal_contrast, 4)
    # The chunk itself: joint 0 at its last step, per episode, for the same noise seeds, with
    # the DDIM steps the closed loop samples with.
    ends = np.array([[float(policy.decode_chunk(
        trace['condition'][i:i + 1], states[i:i + 1, tick],
        torch.Generator().manual_seed(d), steps=runner.ddim_steps)[0, -1, 0])
        for d in range(NOISE_DRAWS)] for i in range(len(episodes))])
    demo_ends = states[:, tick + config.action_head.chunk_size, 0].numpy()
    target = probed.labels[-1]
    report = {'checkpoint': str(checkpoint), 'task': task, 'options': task_options,
              'tick': tick,
              'time_s': round(tick / info.fps, 2),
              'episodes': len(episodes), 'seeds': [seed, seed + len(episodes) - 1],
              'chance': round(1 / 3, 3),
              # A blind stage's accuracy scatters about chance by this (binomial) much.
              'chance_standard_error': round(math.sqrt(2 / 9 / len(episodes)), 3),
              'ridge': RIDGE,
              'held_out_accuracy': accuracy,
              'signal_share': share,
              'signal_contrast': contrast,
              # Per label, the episodes its accuracy is over (fewer: a balanced subset).
              'episodes_scored': {label: len(kept) for label, kept in scored.items()},
              'chunk_end_joint0': {
                  'noise_draws': NOISE_DRAWS, 'ddim_steps': runner.ddim_steps,
                  'noise_share_of_variance': round(noise_share(ends), 3),
                  'by': target,
                  'mean_per_value': {value: round(float(ends[labels[target] == k].mean()), 3)
                                     for k, value in enumerate(probed.values[-1])},
                  # Where the fed episodes themselves were by then (action k is the state at
                  # k + 1): a chunk that turns the right way and stops short of these is
                  # shrunk towards the other answers (BENCHMARKS.md, forty-fifth attempt).
                  'demo_per_value': {value: round(float(demo_ends[labels[target] == k].mean()),
                                                  3)
                                     for k, value in enumerate(probed.values[-1])}}}
    if curve_ticks:
        # Per label and stage, one value per tick, the decision tick last.
        curve.append((accuracy, share))
        report['curve'] = {
            'ticks': [*curve_ticks, tick],
            'seconds': [round(t / info.fps, 2) for t in (*curve_ticks, tick)],
            **{key: {label: {name: [point[k][label][name] for point in curve]
                             for name in stages} for label in scored}
               for k, key in enumerate(('held_out_accuracy', 'signal_share'))}}
    if closed_loop:
        report['closed_loop'] = _closed_loop(runner, task, tick, closed_loop_seed, closed_loop,
                                             execute_ticks, stages, labels, kinematics,
                                             progress, task_options, probed)
    return report


CURVE_STAGES = ('frame_memory_state', 'chunk_memory_state', 'action_condition')


def plot_curve(report: dict[str, Any], path) -> None:
    """The read-outs' accuracy per tick (``report['curve']``), one panel per label, at the two
    memory states and the action head's condition, chance dashed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    curve = report['curve']
    labels = list(curve['held_out_accuracy'])
    fig, axes = plt.subplots(1, len(labels), figsize=(5.5 * len(labels), 3.8), squeeze=False)
    for ax, label in zip(axes[0], labels):
        for stage in CURVE_STAGES:
            values = [np.nan if v is None else v
                      for v in curve['held_out_accuracy'][label][stage]]
            ax.plot(curve['seconds'], values, marker='o', markersize=3,
                    label=stage.replace('_', ' '))
        ax.axhline(report['chance'], color='grey', linestyle='--', linewidth=1, label='chance')
        ax.set_title(f'{report["task"]}: {label}')
        ax.set_xlabel('episode time, s (teacher-forced)')
        ax.set_ylabel('held-out read-out accuracy')
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _episode_info(task: str, seed: int, options: dict[str, str]) -> dict[str, Any]:
    """The episode's info (its options and what the seed drew), as the task builds it."""
    from remem_vla_ros.sim.tasks import make_episode
    return make_episode(task, seed, **options).info


def _stages(policy, observation: dict[str, Any], memory) -> tuple[dict, dict[str, np.ndarray]]:
    """The tick's trace and, per stage, its features (N, F) as float64 numpy."""
    import torch

    with torch.no_grad():
        trace = policy.trace(observation, memory)
    bounds = np.cumsum((0, *policy.group_sizes))             # action, hindsight, frame, chunk
    rows = trace['backbone']
    stages = {
        'frame_memory_state': memory.frame, 'chunk_memory_state': memory.chunk,
        'backbone_frame_memory_rows': rows[:, bounds[2]:bounds[3]],
        'backbone_chunk_memory_rows': rows[:, bounds[3]:bounds[4]],
        'backbone_action_rows': rows[:, bounds[0]:bounds[1]],
        'connector_action_features': trace['action_features'],
        # What POP reconstructs the first frame from (visual: the light on), so POP asks the
        # cue to reach these features, whatever the action features do.
        'connector_hindsight_features': trace['hindsight_features'],
        'action_condition': trace['condition']}
    return trace, {name: x.flatten(1).double().cpu().numpy() for name, x in stages.items()}


class _TickRecorder:
    """A PolicyRunner that keeps what its tick ``tick`` was fed: the frames, the state and the
    memory (a rolled-back tick does not count, as it does not for the runner)."""

    def __init__(self, runner, tick: int) -> None:
        self.runner = runner
        self.tick = tick
        self.fed: tuple | None = None

    def __getattr__(self, name: str):
        return getattr(self.runner, name)

    def reset(self, *args, **kwargs) -> None:
        self.fed = None
        self.runner.reset(*args, **kwargs)

    def infer(self, images, state=None, want_pop: bool = False):
        if self.runner.step == self.tick:
            self.fed = (images, state, self.runner.memory)
        return self.runner.infer(images, state, want_pop)

    def rollback(self) -> None:
        self.runner.rollback()
        if self.runner.step == self.tick:
            self.fed = None


def _closed_loop(runner, task: str, tick: int, seed: int, episodes: int,
                 execute_ticks: int | None, teacher: dict[str, np.ndarray],
                 teacher_labels: dict[str, np.ndarray], kinematics, progress: bool,
                 options: dict[str, Any], probed: ProbedTask) -> dict[str, Any]:
    """The stages at ``tick`` of closed-loop episodes against the teacher-forced ones."""
    from tqdm import tqdm

    from remem_vla_ros.sim.evaluation import run_episode

    recorder = _TickRecorder(runner, tick)
    rows: list[dict[str, np.ndarray]] = []
    infos, outcomes = [], []
    for episode_seed in tqdm(range(seed, seed + episodes), desc='closed-loop episodes',
                             disable=not progress):
        outcome = run_episode(task, episode_seed, 'checkpoint', options, runner=recorder,
                              kinematics=kinematics, execute_ticks=execute_ticks)
        if recorder.fed is None:
            raise ValueError(f'closed-loop episode {episode_seed} ended ({outcome.duration_s:.1f}'
                             f' s) before tick {tick}')
        images, state, memory = recorder.fed
        rows.append(_stages(runner.policy, runner.observation(images, state), memory)[1])
        infos.append(_episode_info(task, episode_seed, options))
        outcomes.append({'seed': episode_seed,
                         **probed.label_values(infos[-1]),
                         'success': bool(outcome.success), 'cause': str(outcome.cause)})
    labels = probed.classes(infos)
    stages = {}
    for name, x in teacher.items():
        if not x.size:
            stages[name] = None
            continue
        closed = np.concatenate([r[name] for r in rows])
        stages[name] = {}
        for label, classes in teacher_labels.items():
            named = fit_read_out(x, classes, 3)(closed)
            stages[name][label] = {
                'accuracy': round(float((named == labels[label]).mean()), 3),
                'drift': drift(x, classes, closed, labels[label], 3)}
    return {'episodes': outcomes, 'seeds': [seed, seed + episodes - 1],
            'success': sum(o['success'] for o in outcomes),
            'execute_ticks': execute_ticks, 'ddim_steps': runner.ddim_steps,
            # Per label, the read-out fitted on every teacher-forced episode, applied to these.
            'stages': stages}
