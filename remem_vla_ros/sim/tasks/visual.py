# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""visual: a cue light shows a colour at the start, then goes dark; touch the block of that
colour.

Three blocks (red, green, yellow) stand in three fixed slots in an order drawn from the seed.
The expert waits at READY until well after the light is off, then touches the cued block: the
frame then shows the blocks but not the cue, so a memoryless policy picks one of three.
"""
from __future__ import annotations

import itertools

import numpy as np

from remem_vla_ros.sim.tasks.common import COLORS, Option, READY, Task, ready, touch, wait
from remem_vla_ros.sim.world import Block, Light, World

SLOT_XY = ((0.68, 0.15), (0.68, 0.0), (0.68, -0.15))
LIGHT_XY = (0.32, -0.25)
# Why 7 cm and not the world's 3.5 cm default: the policy sees 64 x 64 px views, where a 3.5 cm
# light is 3 x 2 px of the third-person view only, and the frozen tiny backbone barely saw its
# colour: with the light on, a linear read-out named the cue from a trained policy's backbone
# rows at the chunk-memory queries in 60 % of episodes, from every other stage at chance
# (BENCHMARKS.md, "twenty-second attempt"). At 7 cm those rows name it in every episode.
LIGHT_RADIUS = 0.07
ORDERS = tuple(','.join(p) for p in itertools.permutations(COLORS))


def add_visual(world: World, cue: str, order: str, cue_s: float) -> None:
    """The visual task's objects (long_horizon composes them with others)."""
    for color, xy in zip(order.split(','), SLOT_XY):
        world.blocks.append(Block(color, COLORS[color], np.array(xy, dtype=float)))
    world.lights.append(Light('cue', np.array(LIGHT_XY), COLORS[cue], cue_s, LIGHT_RADIUS))


def visual_touch(order: str, color: str):
    return touch(SLOT_XY[order.split(',').index(color)])


def visual_end(episode) -> tuple[str, str]:
    """How far the episode got (a label for counting) and what is wrong ('' on success)."""
    touched = [name for name in episode.world.touch_log if name in COLORS]
    cue = episode.info['cue']
    if not touched:
        return 'no coloured block touched', 'no coloured block touched'
    if touched[0] != cue:
        return 'another colour touched first', f'touched {touched[0]} first, the cue was {cue}'
    return "the cue's block touched first", ''


def visual_failure(episode) -> str:
    return visual_end(episode)[1]


class Visual(Task):
    name = 'visual'
    memory = 'the colour the light showed (visual memory)'
    options = (Option('cue', 'colour the light shows', choices=tuple(COLORS)),
               Option('order', 'block colours in the slots, left to right', choices=ORDERS),
               Option('cue_s', 'seconds the light is on', kind=float, bounds=(0.2, 10.0),
                      default=2.0),
               Option('delay_s', 'seconds the arm waits at READY after arriving', kind=float,
                      bounds=(0.0, 60.0), default=3.0))

    def build(self, rng, options):
        world = World()
        add_visual(world, options['cue'], options['order'], options['cue_s'])
        return (world, 'remember the colour of the light, then touch the block of that colour',
                dict(options))

    def truth(self, info):
        return {'color': info['cue']}

    def guess(self, info, rng):
        return {'color': str(rng.choice(list(COLORS)))}

    def plan(self, info, decisions):
        return [*ready(seconds=2.0), *wait(READY, False, info['delay_s']),
                *visual_touch(info['order'], decisions['color']), *ready(), *wait(READY, False,
                                                                                  1.0)]

    def failure(self, episode):
        return visual_failure(episode)

    def progress(self, episode):
        return visual_end(episode)[0]

    def chance(self, info):
        return 1 / len(COLORS)
