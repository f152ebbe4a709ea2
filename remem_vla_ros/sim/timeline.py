# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""An episode as a timeline: the fingertip, the gripper and what they did to the task's objects.

Built from task states (sim/scene.py's ``Scene.state``: what sim_scene_node publishes on
``~/task_state``), so a fast-mode episode and a ros-mode one of the same seed compare event by
event: when the gripper closed and where the tip was, which block it took, where it let go,
which button it pressed; and where each chunk a checkpoint policy executed was heading and
where it planned to let go (``Timeline.plans``; in ros mode from policy_node's
``~/executed_chunk``). Why this exists: two modes that
agree on the outcome rate can fail differently (BENCHMARKS.md fifteenth attempt: in real time
the re-grasp at the centre came down 3.7 cm beside the block).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


class Timeline:
    """Task states of one episode, kept every ``period_s`` of the scene's clock and whenever
    something changes (so no event falls between two samples)."""

    def __init__(self, period_s: float = 1.0 / 30) -> None:
        self.period_s = period_s
        self.samples: list[dict[str, Any]] = []
        self._next_s = 0.0
        self._last_key = None
        # The chunks a checkpoint policy executed (``add_chunk``; in ros mode policy_node's
        # ~/executed_chunk, ros/sim_graph.py).
        self.plans: list[dict[str, Any]] = []

    @staticmethod
    def _key(state: dict[str, Any]):
        return (state['gripper_closed'], tuple(b[2] for b in state['blocks'].values()),
                len(state['press_log']), len(state['touch_log']))

    def add(self, state: dict[str, Any]) -> None:
        key = self._key(state)
        if state['time_s'] + 1e-9 >= self._next_s or key != self._last_key:
            self.samples.append({k: state[k] for k in (
                'time_s', 'tip', 'gripper_closed', 'blocks', 'press_log', 'touch_log')})
            self._next_s = state['time_s'] + self.period_s
            self._last_key = key

    def add_plan(self, time_s: float, tips: np.ndarray, gripper_closed: np.ndarray,
                 closed_before: bool | None = None) -> None:
        """A chunk executed from ``time_s``: its fingertip at each step (K, 3) and whether it
        closes the gripper there (K,); ``closed_before``, the gripper's state it was planned
        from (None: unknown, a change at step 0 is not seen). Kept: where it ends and where
        it plans the gripper to change, the first change only (where a return plans to let go
        of the block: a chunk that turns the right way and lets go short of the pad shows
        here, BENCHMARKS.md forty-fifth attempt)."""
        tips = np.asarray(tips, dtype=float)
        closed = np.asarray(gripper_closed, dtype=bool)
        plan: dict[str, Any] = {'time_s': round(float(time_s), 3),
                                'end_tip': [round(float(v), 4) for v in tips[-1]]}
        before = closed[:1] if closed_before is None else np.array([closed_before])
        changed = np.flatnonzero(closed != np.concatenate([before, closed[:-1]]))
        if changed.size:
            k = int(changed[0])
            plan['gripper_change'] = {'step': k, 'closes': bool(closed[k]),
                                      'tip': [round(float(v), 4) for v in tips[k]]}
        self.plans.append(plan)

    def add_chunk(self, time_s: float, chunk: np.ndarray, kinematics, gripper_threshold: float,
                  closed_before: bool | None = None) -> None:
        """``add_plan`` of an executed chunk of actions (K, 6 or 7: joint targets, then the
        gripper): its fingertip path through ``kinematics`` (sim/ur5_kinematics.py) and its
        gripper closed where the action is above ``gripper_threshold`` (the controller's)."""
        from remem_vla_ros.sim.world import fingertip
        chunk = np.asarray(chunk, dtype=float)
        tips = np.array([fingertip(*kinematics.tool0_transform(q)) for q in chunk[:, :6]])
        closed = (chunk[:, 6] > gripper_threshold if chunk.shape[1] > 6
                  else np.zeros(len(chunk), bool))
        self.add_plan(time_s, tips, closed, closed_before)

    def events(self) -> list[dict[str, Any]]:
        """What changed, in order: ``{'time_s', 'event', 'tip'}`` and the block's position for
        grasps and releases."""
        out: list[dict[str, Any]] = []
        for before, after in zip(self.samples, self.samples[1:]):
            def event(text: str, **extra) -> None:
                out.append({'time_s': after['time_s'], 'event': text, 'tip': after['tip'],
                            **extra})
            if after['gripper_closed'] != before['gripper_closed']:
                event('gripper closes' if after['gripper_closed'] else 'gripper opens')
            for name, (x, y, held) in after['blocks'].items():
                if held != before['blocks'][name][2]:
                    event(f'grasps {name}' if held else f'releases {name}', block=[x, y])
            for button in after['press_log'][len(before['press_log']):]:
                event(f'presses {button}')
            for block in after['touch_log'][len(before['touch_log']):]:
                event(f'touches {block}')
        return out

    def write(self, path: Path, title: str) -> None:
        """``path`` (.json: samples and events) and a plot next to it (.png)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        events = self.events()
        path.write_text(json.dumps({'title': title, 'events': events,
                                    'samples': self.samples, 'plans': self.plans}) + '\n')
        self.plot(path.with_suffix('.png'), title, events)

    def plot(self, path: Path, title: str, events: list[dict[str, Any]]) -> None:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        from remem_vla_ros.sim.world import GRASP_HEIGHT, PRESS_HEIGHT
        t = [s['time_s'] for s in self.samples]
        tip = [s['tip'] for s in self.samples]
        fig, (plane, height, gripper) = plt.subplots(3, 1, figsize=(10, 6), sharex=True,
                                                     height_ratios=[2, 2, 1])
        plane.plot(t, [p[0] for p in tip], label='tip x')
        plane.plot(t, [p[1] for p in tip], label='tip y')
        for name in self.samples[0]['blocks'] if self.samples else ():
            plane.plot(t, [s['blocks'][name][1] for s in self.samples], ':',
                       label=f'{name} y')
        if self.plans:      # where each executed chunk was heading, at its start
            plane.plot([p['time_s'] for p in self.plans],
                       [p['end_tip'][1] for p in self.plans], '.', color='tab:orange',
                       label="chunk's end y")
            lets_go = [p for p in self.plans
                       if not p.get('gripper_change', {'closes': True})['closes']]
            plane.plot([p['time_s'] for p in lets_go],
                       [p['gripper_change']['tip'][1] for p in lets_go], 'x',
                       color='tab:red', label='planned release y')
        plane.set_ylabel('m')
        plane.legend(loc='upper right', fontsize=7)
        height.plot(t, [p[2] for p in tip], color='k', label='tip z')
        height.axhline(GRASP_HEIGHT, color='tab:green', lw=0.8, ls='--', label='grasp height')
        height.axhline(PRESS_HEIGHT, color='tab:red', lw=0.8, ls='--', label='press height')
        height.set_ylabel('m')
        height.legend(loc='upper right', fontsize=7)
        gripper.step(t, [1 if s['gripper_closed'] else 0 for s in self.samples], where='post')
        gripper.set_yticks([0, 1], ['open', 'closed'])
        gripper.set_xlabel('scene time, s')
        at: dict[float, list[str]] = {}          # one label per instant
        for e in events:
            at.setdefault(e['time_s'], []).append(e['event'])
        for time_s, names in at.items():
            for axis in (plane, height, gripper):
                axis.axvline(time_s, color='0.6', lw=0.6)
            height.annotate(', '.join(names), (time_s, height.get_ylim()[1]), rotation=90,
                            fontsize=6, va='top', ha='right')
        plane.set_title(title, fontsize=9)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
