# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``make demo`` / ``remem-vla demo``: the closed loop through the real ROS graph, a few episodes
per memory task, with a small committed checkpoint (checkpoints/, see its RECIPE.md). Its
defaults are tiny-memory-spatial's: three episodes of the spatial task, the one it was trained
on; ``make demo`` then runs tiny-memory-visual on the visual task with its fixed block order,
tiny-memory-sequential on the sequential task and tiny-memory-sequential-pause2 on it with 2 s
rests.

mock_arm_node, sim_scene_node and policy_node run as processes for the whole demo; each task's
episode resets them through their services and lets policy_node drive in real time. It prints
success per task and writes OUT/demo.json, OUT/demo.png (success per task against chance) and
OUT/strips/<task>_<seed>.png (the third-person view once a second) and
OUT/timelines/<task>_<seed>.json and .png (the fingertip, the gripper, and every grasp, release
and press with where it happened: sim/timeline.py). Its episodes take turns
over the answers memory must give (sim/tasks/balanced.py): the spatial demo puts the block back
on the left, middle and right pads, not on one pad three times.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

DEFAULT_CHECKPOINT = 'checkpoints/tiny-memory-spatial'
# How the committed checkpoint is demoed: the tasks it was trained on and the execute_ticks it
# was evaluated with (its RECIPE.md). Another checkpoint takes --tasks and --execute-ticks.
DEFAULT_TASKS = ('spatial',)
DEFAULT_EPISODES = 3
DEFAULT_EXECUTE_TICKS = 15
# 5 DDIM steps, not the checkpoint's 20: its tick then fits 10 Hz on a 2-core CPU (the memory
# clock it was trained on), and in fast mode it scored no worse (33 of 60 against 27 of 60;
# BENCHMARKS.md, "thirteenth attempt").
DEFAULT_DDIM_STEPS = 5
# The demo's nodes share this machine's clock, as a UR driver's controller_manager on the
# policy's machine does: policy_node stamps each trajectory with its planned start, and the
# arm keeps that schedule, delivery included (zero stamps counted from the plan lagged it by
# the 20-30 ms from plan to receipt and lost the right pad nearly always in real time;
# BENCHMARKS.md, "sixteenth attempt").
DEFAULT_STAMP_TRAJECTORIES = True
DEMO_SEED = 200_000          # episodes neither the demos nor the ablation's evaluation used


def run_demo(checkpoint: str, tasks: list[str], out: Path, episodes: int = 1,
             progress: bool = True, execute_ticks: int | None = None,
             ddim_steps: int | None = None, stamp_trajectories: bool | None = None,
             task_options: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """:param execute_ticks: policy_node's execute_ticks (None: its default).
    :param ddim_steps: policy_node's ddim_steps (None: its default, the checkpoint's).
    :param stamp_trajectories: policy_node's smoothing.stamp_trajectories (None: its
        default).
    :param task_options: per task, the task options its episodes are played with (visual
        ``{'order': 'red,green,yellow'}`` for a checkpoint trained on that order)."""
    from remem_vla_ros.ros.graph_evaluation import evaluate_ros, policy_parameters
    from remem_vla_ros.ros.sim_graph import SimGraph
    from remem_vla_ros.sim.tasks.balanced import balanced_seeds

    out = Path(out)
    if not (Path(checkpoint) / 'config.json').is_file():
        raise FileNotFoundError(f'no checkpoint at {checkpoint} (config.json missing): train '
                                f'one with `remem-vla ablation` or pass --checkpoint DIR')
    options = {task: (task_options or {}).get(task) or None for task in tasks}
    # Seeds first: options that leave one answer are refused before any process starts.
    seeds = {task: balanced_seeds(task, episodes, DEMO_SEED, options=options[task])
             for task in tasks}
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    with SimGraph(tasks[0], log_dir=out / 'logs', checkpoint=checkpoint,
                  policy_parameters=policy_parameters(execute_ticks, ddim_steps,
                                                      stamp_trajectories)) as graph:
        for task in tasks:
            result = evaluate_ros(task, episodes, 'checkpoint', options=options[task],
                                  checkpoint=checkpoint, progress=progress,
                                  strips=out / 'strips', graph=graph,
                                  timelines=out / 'timelines', seeds=seeds[task])
            result['options'] = options[task] or {}
            results[task] = result
            print(f'{task:>13}: {result["success_rate"]:.0%} success over {episodes} '
                  f'episode(s) (chance {result["chance"]:.0%})'
                  + ''.join(f'; {o["cause"]}' for o in result['outcomes'] if o['cause']),
                  flush=True)
    (out / 'demo.json').write_text(json.dumps(results, indent=2) + '\n')
    _plot(results, out / 'demo.png')
    return results


def _plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    tasks = list(results)
    fig, ax = plt.subplots(figsize=(1.4 * len(tasks) + 1, 3))
    ax.bar(tasks, [results[t]['success_rate'] for t in tasks], color='tab:green',
           label='success (ros mode)')
    ax.scatter(tasks, [results[t]['chance'] for t in tasks], color='k', marker='_', s=400,
               label='chance')
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.tick_params(axis='x', labelsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
