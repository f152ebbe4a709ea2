# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla inspect``: what the memory does in one closed-loop episode.

Per tick: the mean row norm of both memory levels and how much each tick changed them (the
frame level every tick, the chunk level only at its boundaries), and the Past Observation
Prediction next to the frame it reconstructs. Writes OUT/memory.json, OUT/memory.png (norms
and updates against the episode step, chunk boundaries marked) and OUT/pop.png (an image strip:
the camera now, the POP reconstruction, its target).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def _rows(x) -> float:
    return float(x.norm(dim=-1).mean()) if x.numel() else 0.0


def inspect(checkpoint: str, task: str, seed: int, out: Path,
            options: dict[str, Any] | None = None, max_duration_s: float | None = None,
            execute_ticks: int | None = None, ddim_steps: int = 0) -> dict[str, Any]:
    """:param execute_ticks: policy_node's execute_ticks (None: its default).
    :param ddim_steps: DDIM steps per chunk (0: the checkpoint's), as ``remem-vla eval``."""
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.model.heads import resize
    from remem_vla_ros.sim.evaluation import run_episode
    import torch

    runner = PolicyRunner(checkpoint, ddim_steps=ddim_steps)
    config = runner.policy.config
    ticks: list[dict[str, Any]] = []
    images: list[tuple[int, np.ndarray, np.ndarray | None]] = []
    camera = config.image_head.camera if config.image_head.enabled else 'third_person'

    def on_tick(t, frames, result, runner) -> None:
        if result.hold is not None and result.chunk is None:
            return                              # the model did not run this tick
        before, after = runner.previous_memory, runner.memory
        ticks.append({
            'time_s': round(t, 3), 'step': int(before.step[0]),
            'frame_norm': _rows(after.frame), 'chunk_norm': _rows(after.chunk),
            'frame_update': _rows(after.frame - before.frame),
            'chunk_update': _rows(after.chunk - before.chunk)})
        images.append((int(before.step[0]), frames[camera], result.pop))

    outcome = run_episode(task, seed, 'checkpoint', options, runner=runner,
                          max_duration_s=max_duration_s, on_tick=on_tick,
                          execute_ticks=execute_ticks)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    target_of = _target(config.image_head.target, [frame for _, frame, _ in images])
    report = {'checkpoint': str(checkpoint), 'task': task, 'seed': seed,
              'success': outcome.success, 'cause': outcome.cause,
              'execute_ticks': execute_ticks, 'ddim_steps': runner.ddim_steps,
              'memory': {'levels': config.memory.levels, 'propagation': config.memory.propagation,
                         'chunk_interval': config.memory.chunk_interval,
                         'frame_beta': config.memory.frame_beta,
                         'chunk_beta': config.memory.chunk_beta},
              'pop_target': config.image_head.target if config.image_head.enabled else None,
              'ticks': ticks}
    errors = []
    for i, (_, _, pop) in enumerate(images):
        if pop is not None:
            size = pop.shape[0]
            target = resize(torch.from_numpy(target_of(i))[None, None], size)[0, 0]
            errors.append(float(np.abs(pop.astype(np.float32) - target.numpy()).mean()))
            ticks[i]['pop_error'] = round(errors[-1], 2)
    if errors:
        report['pop_mean_abs_error'] = round(float(np.mean(errors)), 2)
    (out / 'memory.json').write_text(json.dumps(report, indent=2) + '\n')
    _plot_memory(report, out / 'memory.png')
    if errors:
        _plot_pop([(i, *im) for i, im in enumerate(images) if im[2] is not None], target_of,
                  out / 'pop.png')
    return report


def _target(target: str, frames: list[np.ndarray]):
    """The frame POP reconstructs at tick i: the first one, or the one M ticks before."""
    if target == 'first':
        return lambda i: frames[0]
    back = int(target.split(':')[1])
    return lambda i: frames[max(i - back, 0)]


def _plot_memory(report: dict[str, Any], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    ticks = report['ticks']
    steps = [t['step'] for t in ticks]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for level, color in (('frame', 'tab:blue'), ('chunk', 'tab:orange')):
        top.plot(steps, [t[f'{level}_norm'] for t in ticks], color=color, label=f'{level} level')
        bottom.plot(steps, [t[f'{level}_update'] for t in ticks], color=color,
                    label=f'{level} level')
    k = report['memory']['chunk_interval']
    for axis in (top, bottom):
        for boundary in range(k, max(steps, default=0) + 1, k):
            axis.axvline(boundary, color='grey', lw=0.5, ls=':')
    top.set_ylabel('memory row norm')
    bottom.set_ylabel('update per tick')
    bottom.set_xlabel('episode step (dotted: chunk boundaries)')
    top.legend(fontsize=8)
    top.set_title(f'{report["task"]} seed {report["seed"]}: '
                  f'{"success" if report["success"] else report["cause"]}', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_pop(images, target_of, path: Path, columns: int = 8) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    picks = np.linspace(0, len(images) - 1, min(columns, len(images))).round().astype(int)
    fig, axes = plt.subplots(3, len(picks), figsize=(1.3 * len(picks), 4.2), squeeze=False)
    for c, pick in enumerate(picks):
        i, step, frame, pop = images[pick]
        for r, (image, title) in enumerate(((frame, f'step {step}'), (pop, 'POP'),
                                            (target_of(i), 'target'))):
            axes[r, c].imshow(image)
            axes[r, c].set_axis_off()
            axes[r, c].set_title(title, fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
