# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""episodic: push the block across the line exactly the instructed number of times.

The block sits on one side of a white line. Each push carries it across with the closed
gripper; after each push the arm waits at READY. The block's side shows the parity of the
pushes so far, nothing shows the count: after 0 and 2 pushes (or 1 and 3) the frame is the same.
The block rides a slider with a detent on either side: released near one, it sits exactly on
it, so where a push left it cannot count the pushes either (without detents the perturbed
demos' and the policies' pushes left it further off with each, and with that cue a policy
without memory scored 47 % against chance's 25 %, the chunk schedule's phase drawn:
BENCHMARKS.md, forty-third attempt).

Chance: at the decision points whose side matches the instructed count's parity, a memoryless
policy can only stop with one probability; for 2 or 3 pushes the target is the second such
point, and the best it can do is 1/4 (``best_stopping``).
"""
from __future__ import annotations

import numpy as np

from remem_vla_ros.sim.tasks.common import (
    best_stopping, CLEAR_Z, Option, PAUSE_S, READY, Task, Waypoint, ready, wait)
from remem_vla_ros.sim.world import BLOCK_SIZE, Block, PUSH_RADIUS, Stripe, World

LINE_X = (0.38, 0.66)
SIDE_Y = 0.08              # block centre, either side of the line at y = 0
BLOCK_X = 0.52
PUSH_Z = 0.02
MAX_PUSHES = 7             # where the oracle gives up
BLOCK_COLOR = (150, 60, 200)


def _push(from_y: float) -> list[Waypoint]:
    """From the block's side ``from_y`` across the line to the mirrored side, in 1 cm steps
    (joint-space interpolation between far waypoints bends the tip's path, and a bent push
    shoves the block sideways), then 1 cm back before lifting, clear of the block."""
    sign = np.sign(from_y)
    behind = from_y + sign * (PUSH_RADIUS + 0.02)
    through = -from_y + sign * PUSH_RADIUS       # leaves the block exactly at -from_y
    steps = int(np.ceil(abs(through - behind) / 0.01))
    push = [Waypoint((BLOCK_X, float(y), PUSH_Z), True, 1.2 / steps)
            for y in np.linspace(behind, through, steps + 1)[1:]]
    back = through + sign * 0.01
    return [Waypoint((BLOCK_X, behind, CLEAR_Z), True, 1.0),
            Waypoint((BLOCK_X, behind, PUSH_Z), True, 0.6), *push,
            Waypoint((BLOCK_X, back, PUSH_Z), True, 0.2),
            Waypoint((BLOCK_X, back, CLEAR_Z), True, 0.5)]


def _cycle(from_y: float) -> list[Waypoint]:
    """One push from ``from_y``, the way back to READY and the rest there before the next
    decision."""
    return [*_push(from_y), *ready(closed=True, seconds=1.0), *wait(READY, True, PAUSE_S)]


class Episodic(Task):
    name = 'episodic'
    memory = 'how many times the block has crossed (episodic memory)'
    # Room for one push more than instructed: the expert's demo ends 2 s after its last rest,
    # too soon for another crossing, so without this a policy that always pushes again
    # scored 70 % against chance's 25 % (BENCHMARKS.md, forty-second attempt).
    overshoot_s = sum(w.seconds for w in _cycle(SIDE_Y))
    options = (Option('pushes', 'times to push the block across', kind=int, choices=(2, 3),
                      bounds=(2, 5)),)

    def build(self, rng, options):
        detents = ((BLOCK_X, -SIDE_Y), (BLOCK_X, SIDE_Y))
        world = World(blocks=[Block('block', BLOCK_COLOR, np.array([BLOCK_X, -SIDE_Y]),
                                    detents=detents)],
                      stripes=[Stripe(np.array([LINE_X[0], 0.0]), np.array([LINE_X[1], 0.0]))])
        n = options['pushes']
        return (world, f'push the block across the line exactly {n} times',
                {**options, 'crossings': 0, 'side': -1})

    def truth(self, info):
        return {'pushes': info['pushes']}

    def guess(self, info, rng):
        # The block's side rules out the wrong parity; among the points of the right parity
        # (n is the (n // 2)-th of them) stop at each with the best single probability.
        n = info['pushes']
        p, _ = best_stopping(n // 2)
        k = n % 2
        while k < MAX_PUSHES and rng.random() >= p:
            k += 2
        return {'pushes': k}

    def plan(self, info, decisions):
        # The gripper closes at once (the tip is high); the arm pauses at READY before each
        # decision, so the decision frames are still ones.
        moves = [*ready(closed=True, seconds=1.5), *wait(READY, True, PAUSE_S)]
        y = -SIDE_Y
        for _ in range(decisions['pushes']):
            moves += _cycle(y)
            y = -y
        return moves + wait(READY, True, 1.0)

    def observe(self, episode):
        info = episode.info
        block = episode.world.block('block')
        # A crossing counts once the block is clearly over (half a block past the line).
        side = info['side']
        if side * block.xy[1] < -BLOCK_SIZE / 2:
            info['side'] = -side
            info['crossings'] += 1

    def failure(self, episode):
        crossings, target = episode.info['crossings'], episode.info['pushes']
        if crossings != target:
            return f'pushed across {crossings} times instead of {target}'
        return ''

    def progress(self, episode):
        # Short or over by how many, not the counts themselves: the same label for 2 and 3.
        off = episode.info['crossings'] - episode.info['pushes']
        if off == 0:
            return 'pushed the instructed times'
        pushes = 'push' if abs(off) == 1 else 'pushes'
        return f'{-off} {pushes} short' if off < 0 else f'{off} {pushes} too many'

    def chance(self, info):
        n = info['pushes']
        return best_stopping(n // 2)[1]
