# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""sequential: press the three buttons in the instructed order, each once.

The instruction names the order; the buttons look the same before and after a press, and the
arm waits at READY between presses, so the frame never shows how far along the sequence is.

Chance: at each of the three identical-looking decision points a memoryless policy presses a
button drawn from one fixed distribution; the right sequence of three distinct buttons has
probability at most (1/3)^3 = 1/27 (even when told how many presses to make).
"""
from __future__ import annotations

import itertools

import numpy as np

from remem_vla_ros.sim.tasks.common import (
    COLORS, Option, PAUSE_S, READY, Task, press, ready, wait)
from remem_vla_ros.sim.world import Button, World

BUTTON_XY = {'red': (0.50, 0.16), 'green': (0.50, 0.0), 'yellow': (0.50, -0.16)}
ORDERS = tuple(','.join(p) for p in itertools.permutations(BUTTON_XY))
FIRST_READY_S = 1.5     # from the start pose to READY
TO_BUTTON_S = 1.0       # READY to above a button
BACK_S = 1.0            # above the button back to READY


def decision_times_s(pause_s: float = PAUSE_S) -> tuple[float, ...]:
    """When the expert leaves READY for each press, in seconds from the start: the three
    decision points, each after a rest of ``pause_s`` (at 10 Hz and 0.5 s: ticks 20, 65, 110).
    Perturbations shift the joints, never the plan's clock."""
    cycle = sum(w.seconds for w in press((0.0, 0.0), seconds=TO_BUTTON_S)) + BACK_S + pause_s
    return tuple(FIRST_READY_S + pause_s + d * cycle for d in range(len(BUTTON_XY)))


class Sequential(Task):
    name = 'sequential'
    memory = 'which buttons are already pressed (sequential memory)'
    options = (Option('order', 'button colours in the order to press them', choices=ORDERS),
               # Longer than a chunk interval (3 s at 10 Hz), the rests ask for long-term
               # memory: a still frame for many ticks before every decision. Longer than the
               # 30-step action chunk they also ask when to leave READY (BENCHMARKS.md,
               # thirty-sixth attempt: at 4 s every memory level failed).
               Option('pause_s', 'seconds the arm rests at READY before each press',
                      kind=float, bounds=(0.0, 30.0), default=PAUSE_S))

    def build(self, rng, options):
        world = World(buttons=[Button(name, np.array(xy), color=COLORS[name])
                               for name, xy in BUTTON_XY.items()])
        order = options['order'].split(',')
        return (world, f'press the {order[0]}, then the {order[1]}, then the {order[2]} button',
                dict(options))

    def truth(self, info):
        return {'presses': info['order'].split(',')}

    def guess(self, info, rng):
        return {'presses': [str(rng.choice(list(BUTTON_XY))) for _ in BUTTON_XY]}

    def plan(self, info, decisions):
        # The arm pauses at READY before each decision, so the decision frames are still ones.
        pause = info['pause_s']
        moves = [*ready(seconds=FIRST_READY_S), *wait(READY, False, pause)]
        for name in decisions['presses']:
            moves += [*press(BUTTON_XY[name], seconds=TO_BUTTON_S), *ready(seconds=BACK_S),
                      *wait(READY, False, pause)]
        return moves + wait(READY, False, 1.0)

    def failure(self, episode):
        pressed = episode.world.press_log
        order = episode.info['order'].split(',')
        if pressed != order:
            return f'pressed {",".join(pressed) or "nothing"} instead of {",".join(order)}'
        return ''

    def progress(self, episode):
        pressed, order = episode.world.press_log, episode.info['order'].split(',')
        # right: how many presses, from the first, follow the order
        right = next((i for i, (got, wanted) in enumerate(zip(pressed, order)) if got != wanted),
                     min(len(pressed), len(order)))
        if pressed == order:
            return f'{right} right'
        if right == len(order):             # all in order, then a press too many
            return f'{right} right, then pressed again'
        if len(pressed) == right:
            return f'{right} right, then stopped' if right else 'pressed nothing'
        return f'{right} right, then a wrong press'

    def chance(self, info):
        return (1 / len(BUTTON_XY)) ** len(BUTTON_XY)
