# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""spatial: put the block back (the paper's Rearrange Block).

The block starts on one of three pads; the expert moves it to the centre, presses the button,
and returns it to the pad it started on. By then the three pads look alike: only memory of
the start tells them apart. A memoryless policy picks one of three: chance 1/3.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from remem_vla_ros.sim.tasks.common import (APPROACH_S, CLEAR_Z, CLEARANCE_TOLERANCE, Episode,
                                             Option, Task, Waypoint, pick, place, press)
from remem_vla_ros.sim.world import Block, Button, Pad, World

PAD_XY = {'left': (0.55, 0.2), 'middle': (0.55, 0.0), 'right': (0.55, -0.2)}
CENTRE_XY = (0.38, 0.0)
BUTTON_XY = (0.38, 0.22)
BLOCK_COLOR = (40, 90, 220)
# The steps spatial_observe marks done in the episode's info, none at the start.
SPATIAL_STEPS = {'picked_up': False, 'visited_centre': False}


def add_spatial(world: World, start: str) -> None:
    """The spatial task's objects (long_horizon composes them with others)."""
    world.pads += [Pad(name, np.array(xy)) for name, xy in PAD_XY.items()]
    world.blocks.append(Block('block', BLOCK_COLOR, np.array(PAD_XY[start], dtype=float)))
    world.buttons.append(Button('button', np.array(BUTTON_XY)))


def spatial_plan(start: str, return_pad: str) -> list[Waypoint]:
    return [*pick(PAD_XY[start]), *place(CENTRE_XY), *press(BUTTON_XY),
            *pick(CENTRE_XY), *place(PAD_XY[return_pad])]


def spatial_observe(episode: Episode) -> None:
    block = episode.world.block('block')
    if block.held:
        episode.info['picked_up'] = True
    if not block.held and np.linalg.norm(block.xy - np.array(CENTRE_XY)) < 0.03:
        episode.info['visited_centre'] = True


def spatial_finish(episode: Episode, tip) -> list[Waypoint] | None:
    """From the moment the button has been pressed (the block visited the centre before):
    up to clearance (unless there), pick the block wherever it is unless it is held, and put
    it on its start pad. Before that, None: the policy has not reached the return yet."""
    world, info = episode.world, episode.info
    if not info.get('visited_centre') or world.button('button').presses < 1:
        return None
    block = world.block('block')
    pad = PAD_XY[info['start_pad']]
    # Up to clearance first unless there already (the moves below start at clearance).
    lift = [] if tip[2] >= CLEAR_Z - CLEARANCE_TOLERANCE else \
        [Waypoint((float(tip[0]), float(tip[1]), CLEAR_Z), block.held, 0.6)]
    if block.held:
        return [*lift, *place(pad, _approach_s(tip, pad, CENTRE_XY))]
    return [*lift, *pick(tuple(block.xy), _approach_s(tip, block.xy, BUTTON_XY)),
            *place(pad)]


def _approach_s(tip, target, usual_start, seconds: float = 1.5) -> float:
    """The first move's time from ``tip`` to above ``target``: the plan's ``seconds`` from
    where the plan starts it (``usual_start``), less in proportion from nearer. A full 1.5 s
    from just above the block is a hover the plain demos never show, and a policy trained on
    such takeovers learned to hover there (BENCHMARKS.md, eighteenth attempt)."""
    usual = float(np.linalg.norm(np.subtract(target, usual_start)))
    here = float(np.linalg.norm(np.subtract(target, tip[:2])))
    return float(np.clip(seconds * here / max(usual, 1e-6), 0.3, seconds))


def spatial_end(episode: Episode) -> tuple[str, str]:
    """How far the episode got (a label that repeats across episodes, for counting) and what
    is wrong at its end ('' on success), from one walk through the task's steps."""
    world, info = episode.world, episode.info
    if not info.get('visited_centre'):
        # Never picked up (the grasp missed) or dropped on the way: different skills.
        if not info.get('picked_up'):
            return 'never picked up', 'block never picked up'
        return 'picked up, never placed at the centre', 'block never placed at the centre'
    if world.button('button').presses < 1:
        return 'button not pressed', 'button not pressed'
    block = world.block('block')
    start = next(p for p in world.pads if p.name == info['start_pad'])
    if world.on_pad(block, start):
        return 'back on its pad', ''
    # Where it went tells a wrong memory (another pad) from a lost grasp (no pad).
    other = next((p.name for p in world.pads if world.on_pad(block, p)), None)
    where = f'on the {other} pad' if other else \
        f'at ({block.xy[0]:.2f}, {block.xy[1]:.2f}), on no pad' + (', held' if block.held
                                                                  else '')
    return ('on another pad' if other else 'on no pad',
            f'block not back on the {info["start_pad"]} pad: {where}')


def spatial_failure(episode: Episode) -> str:
    return spatial_end(episode)[1]


class Spatial(Task):
    name = 'spatial'
    memory = 'where the block started (spatial memory)'
    options = (Option('start_pad', 'pad the block starts on', choices=tuple(PAD_XY)),)

    def build(self, rng, options):
        world = World()
        add_spatial(world, options['start_pad'])
        return world, 'put the block back where it was', {**options, **SPATIAL_STEPS}

    def truth(self, info):
        return {'return_pad': info['start_pad']}

    def guess(self, info, rng):
        return {'return_pad': str(rng.choice(list(PAD_XY)))}

    def plan(self, info, decisions: dict[str, Any]):
        return spatial_plan(info['start_pad'], decisions['return_pad'])

    def observe(self, episode):
        spatial_observe(episode)

    def finish(self, episode, tip):
        return spatial_finish(episode, tip)

    def failure(self, episode):
        return spatial_failure(episode)

    def progress(self, episode):
        return spatial_end(episode)[0]

    def chance(self, info):
        return 1 / len(PAD_XY)
