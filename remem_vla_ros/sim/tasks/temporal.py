# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""temporal: press and hold the button for the instructed number of seconds, then release.

Nothing in view counts the time: while the button is held every frame is the same. Success:
one press, held within TOLERANCE_S of the instructed time.

Chance: a policy that sees only the current frame (and the instruction) can only release with
one probability p per tick while holding, so its hold is geometric; ``chance`` is the success
of the best such p for the instructed time (about 0.17, 0.11 and 0.08 for 2, 3 and 4 s).
"""
from __future__ import annotations

import numpy as np

from remem_vla_ros.sim.tasks.common import Option, READY, Task, press, ready, wait
from remem_vla_ros.sim.world import Button, World

BUTTON_XY = (0.48, 0.0)
TOLERANCE_S = 0.45
TICK_S = 0.1                # the policy decides at 10 Hz
# The button reads as pressed this much longer than the hold waypoint: the tip is below the
# press height on the way down and up (measured at 125 Hz; see test_tasks.py).
RAMPS_S = 0.23


def _window(hold_s: float) -> tuple[int, int]:
    """Ticks after the press at which a release succeeds: [first, last]."""
    return (int(np.ceil((hold_s - TOLERANCE_S) / TICK_S - 1e-9)),
            int(np.floor((hold_s + TOLERANCE_S) / TICK_S + 1e-9)))


def best_hazard(hold_s: float) -> tuple[float, float]:
    """The per-tick release probability that maximises a geometric hold's success, and it."""
    first, last = _window(hold_s)
    q = np.linspace(0.5, 0.9999, 20000)
    success = q ** (first - 1) - q ** last
    best = int(np.argmax(success))
    return float(1 - q[best]), float(success[best])


class Temporal(Task):
    name = 'temporal'
    memory = 'how long the button has been held (temporal memory)'
    options = (Option('hold_s', 'seconds to hold the button', kind=int, choices=(2, 3, 4),
                      bounds=(1, 8)),)

    def build(self, rng, options):
        world = World(buttons=[Button('button', np.array(BUTTON_XY))])
        hold = options['hold_s']
        return (world, f'press and hold the button for {hold:g} seconds, then release it',
                dict(options))

    def truth(self, info):
        return {'hold_s': float(info['hold_s'])}

    def guess(self, info, rng):
        p, _ = best_hazard(info['hold_s'])
        ticks = min(int(rng.geometric(p)), 120)
        return {'hold_s': ticks * TICK_S}

    def plan(self, info, decisions):
        return [*ready(seconds=1.5),
                *press(BUTTON_XY, hold_s=max(decisions['hold_s'] - RAMPS_S, 0.0), seconds=1.0),
                *ready(seconds=1.0), *wait(READY, False, 1.0)]

    def failure(self, episode):
        button = episode.world.button('button')
        target = episode.info['hold_s']
        if button.pressed:
            return 'button still held at the end'
        if button.presses == 0:
            return 'button never pressed'
        if button.presses > 1:
            return f'button pressed {button.presses} times'
        held = button.holds[0]
        if abs(held - target) > TOLERANCE_S:
            return f'held {held:.2f} s instead of {target:g} s'
        return ''

    def progress(self, episode):
        button = episode.world.button('button')
        if button.presses == 0:
            return 'never pressed'
        if button.presses > 1:
            return 'pressed more than once'
        if button.pressed:
            return 'still held at the end'
        error = button.holds[0] - episode.info['hold_s']
        if abs(error) <= TOLERANCE_S:
            return 'held for the instructed time'
        return 'released early' if error < 0 else 'released late'

    def chance(self, info):
        return best_hazard(info['hold_s'])[1]
