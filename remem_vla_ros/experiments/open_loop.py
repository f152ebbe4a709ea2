# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla open-loop``: how far a policy's chunks are from the demos, with the demo driving.

Closed loop mixes two questions: does the policy predict its demos, and does it recover from
where its own errors take it. This answers the first alone. The policy is fed a recorded
episode frame by frame (images and state, its memory following the demo as in training), and
each tick's chunk is compared with what the demo did next: for each chunk row k (k + 1 frames
ahead), the distance between the fingertip positions (forward kinematics of the 6 joints) of
the chunk and of the demo's action at that frame, and whether the gripper rows agree.

A grasp in the simulated tasks needs the tip within 3 cm of the block: rows that miss by more
on their own training demos cannot succeed in closed loop either. ``hit_share`` is the share of
ticks within that radius. A tick window narrows the summary to one phase of the episodes: in the
visual task, ticks 35-47 (at rest, before the move) with row 29 (3 s ahead, at the chosen block)
ask whether the policy has picked the right block while it still waits.

With ``--curve`` it runs over a training run's intermediate checkpoints instead (the
trainer's ``checkpoints/step-*``): the same report per checkpoint, as a learning curve. A run
whose decision is not forming by the middle of its steps can be stopped or told apart in
minutes, where the closed-loop evaluation waits for the end (BENCHMARKS.md, twenty-eighth
attempt).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import numpy as np

ROWS = (0, 4, 9, 14, 29)        # chunk rows reported: 0.1, 0.5, 1, 1.5 and 3 s ahead
HIT_RADIUS_M = 0.03             # the grasp tolerance of the simulated tasks


def fingertips(kinematics, joints: np.ndarray) -> np.ndarray:
    """(N, 6) joint positions -> (N, 3) fingertip positions in the base frame, m."""
    from remem_vla_ros.sim.world import fingertip
    return np.array([fingertip(*kinematics.tool0_transform(q))
                     for q in np.asarray(joints, dtype=float)])


def episode_errors(runner, frames: list, rows: Iterable[int], kinematics
                   ) -> dict[int, dict[str, np.ndarray]]:
    """Teacher-forced ticks over one episode's frames -> per row: tip error (m) per tick and
    gripper agreement per tick (ticks whose row lies past the episode's end are left out)."""
    actions = np.stack([f.action for f in frames])
    truth_tips = fingertips(kinematics, actions[:, :6])
    rows = list(rows)
    chunks = []
    runner.reset(frames[0].task)
    for frame in frames:
        chunks.append(runner.infer(frame.images, frame.state).chunk)
        if len(chunks) == 1 and max(rows) >= len(chunks[0]):   # say so before the long part
            raise ValueError(f'row {max(rows)} is past the checkpoint\'s chunk of '
                             f'{len(chunks[0])}')
    chunks = np.stack(chunks)                                  # (T, K, A)
    out = {}
    for k in rows:
        ticks = np.arange(len(frames) - k)
        if len(ticks) == 0:
            continue
        tips = fingertips(kinematics, chunks[ticks, k, :6])
        out[k] = {'tip_error_m': np.linalg.norm(tips - truth_tips[ticks + k], axis=1),
                  'gripper_agrees': (chunks[ticks, k, 6] >= 0.5) == (actions[ticks + k, 6] >= 0.5)}
    return out


def open_loop(runner, dataset, episodes: list[int], rows: Iterable[int] = ROWS,
              progress: bool = True, ticks: tuple[int, int] | None = None,
              hit_radius_m: float = HIT_RADIUS_M
              ) -> tuple[dict[str, Any], dict[str, dict[str, list]]]:
    """The report: per row, the tip error's mean / p90 / max in cm, the share of ticks within
    ``hit_radius_m`` and the gripper agreement, over the ticks of ``episodes`` and per
    episode; and the per-tick errors for plotting ({episode: {row: [m per tick]}}, what
    plot_open_loop draws: always every tick).

    :param ticks: (first, last) tick, both included, that the summaries cover (default: all).
    """
    from tqdm import tqdm

    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    kinematics = UR5Kinematics()
    rows = list(rows)
    if ticks is not None and not 0 <= ticks[0] <= ticks[1]:
        raise ValueError(f'the tick window must be FIRST LAST with 0 <= FIRST <= LAST, got '
                         f'{ticks[0]} {ticks[1]}')
    if not hit_radius_m > 0:
        raise ValueError(f'the hit radius must be > 0, got {100 * hit_radius_m:g} cm')
    for e in episodes:
        if not 0 <= e < dataset.num_episodes:
            raise ValueError(f'episode {e} is not in the dataset (it has '
                             f'{dataset.num_episodes})')
    if ticks is not None and all(dataset.episode_length(e) <= ticks[0] for e in episodes):
        raise ValueError(f'no tick of the episodes lies in the window {ticks[0]} {ticks[1]} '
                         f'(the longest has {max(map(dataset.episode_length, episodes))} ticks)')
    per_episode = {}
    for e in tqdm(episodes, desc='open loop', disable=not progress):
        per_episode[e] = episode_errors(runner, list(dataset.frames(e)), rows, kinematics)

    window = slice(None) if ticks is None else slice(ticks[0], ticks[1] + 1)
    in_window = {e: {k: {name: values[window] for name, values in v.items()}
                     for k, v in per_episode[e].items() if len(v['tip_error_m'][window])}
                 for e in episodes}
    if not any(in_window.values()):     # the window lies in the last rows' blind ends
        raise ValueError(f'no tick in the window {ticks[0]} {ticks[1]} has the rows {rows} '
                         'inside its episode')

    def summary(errors: np.ndarray, agrees: np.ndarray) -> dict[str, float]:
        cm = 100 * errors
        return {'tip_error_cm_mean': round(float(cm.mean()), 2),
                'tip_error_cm_p90': round(float(np.percentile(cm, 90)), 2),
                'tip_error_cm_max': round(float(cm.max()), 2),
                'hit_share': round(float((errors < hit_radius_m).mean()), 3),
                'gripper_agreement': round(float(agrees.mean()), 3), 'ticks': int(len(cm))}

    report: dict[str, Any] = {'episodes': list(episodes), 'hit_radius_cm': 100 * hit_radius_m,
                              'ticks': list(ticks) if ticks else None,
                              'rows': {}, 'per_episode': {}}
    for k in rows:
        parts = [in_window[e][k] for e in episodes if k in in_window[e]]
        if parts:
            report['rows'][str(k)] = summary(np.concatenate([p['tip_error_m'] for p in parts]),
                                             np.concatenate([p['gripper_agrees']
                                                             for p in parts]))
    for e in episodes:
        report['per_episode'][str(e)] = {str(k): summary(v['tip_error_m'], v['gripper_agrees'])
                                         for k, v in in_window[e].items()}
    every_tick = {str(e): {str(k): v['tip_error_m'].tolist() for k, v in per_episode[e].items()}
                  for e in episodes}
    return report, every_tick


def plot_open_loop(ticks: dict[str, dict[str, list]], fps: float, path: Path) -> None:
    """Tip error per tick over each episode (open_loop's second value), one line per row; the
    3 cm grasp tolerance."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    episodes = list(ticks)
    fig, axes = plt.subplots(len(episodes), 1, figsize=(8, 2.2 * len(episodes)), squeeze=False)
    for ax, e in zip(axes[:, 0], episodes):
        for k, errors in ticks[e].items():
            ax.plot(np.arange(len(errors)) / fps, 100 * np.array(errors),
                    label=f'row {k} ({(int(k) + 1) / fps:g} s ahead)', lw=1)
        ax.axhline(3.0, color='k', ls=':', lw=1)
        ax.set_ylabel(f'episode {e}\ntip error, cm')
    axes[0, 0].legend(fontsize=7, ncol=len(ticks[episodes[0]]))
    axes[-1, 0].set_xlabel('episode time, s (dotted: the 3 cm grasp tolerance)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_checkpoints(run: Path) -> list[tuple[int, Path]]:
    """A training run's intermediate checkpoints with weights, (step, directory) by step."""
    from remem_vla_ros.training.trainer import CHECKPOINTS
    found = sorted((int(p.name.split('-')[1]), p)
                   for p in (Path(run) / CHECKPOINTS).glob('step-*')
                   if (p / 'model.safetensors').is_file())
    if not found:
        raise ValueError(f'no {CHECKPOINTS}/step-* with weights under {run}: --curve takes a '
                         f'training run\'s out directory')
    return found


def learning_curve(run: Path, dataset, episodes: list[int], rows: Iterable[int] = ROWS,
                   progress: bool = True, ticks: tuple[int, int] | None = None,
                   hit_radius_m: float = HIT_RADIUS_M, ddim_steps: int = 0
                   ) -> list[dict[str, Any]]:
    """open_loop's summary rows for every intermediate checkpoint of ``run``: a list of
    {'step', 'checkpoint', 'rows'}, by step. ``ddim_steps`` 0: each checkpoint's own."""
    from tqdm import tqdm

    from remem_vla_ros.inference.runner import PolicyRunner
    curve = []
    for step, path in tqdm(run_checkpoints(run), desc='checkpoints', disable=not progress):
        runner = PolicyRunner(str(path), ddim_steps=ddim_steps)
        report, _ = open_loop(runner, dataset, episodes, rows, progress=False, ticks=ticks,
                              hit_radius_m=hit_radius_m)
        curve.append({'step': step, 'checkpoint': str(path), 'rows': report['rows']})
    return curve


def plot_learning_curve(curve: list[dict[str, Any]], hit_radius_cm: float, path: Path) -> None:
    """Per row: the share of ticks within the hit radius and the mean tip error, by step."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    steps = [point['step'] for point in curve]
    fig, (hits, errors) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for k in curve[-1]['rows']:
        hits.plot(steps, [100 * p['rows'][k]['hit_share'] for p in curve], marker='o',
                  label=f'row {k}')
        errors.plot(steps, [p['rows'][k]['tip_error_cm_mean'] for p in curve], marker='o')
    hits.set_ylabel(f'ticks within {hit_radius_cm:g} cm, %')
    hits.set_ylim(0, 100)
    hits.legend(fontsize=7)
    errors.set_ylabel('mean tip error, cm')
    errors.set_xlabel('training step')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
