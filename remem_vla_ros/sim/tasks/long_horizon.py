# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""long_horizon: visual then spatial memory in one 60 s episode (600 frames at 10 Hz).

The cue light shows a colour at the start; the arm then puts the block back where it was
(spatial), waits at READY, and at the end touches the block of the cue's colour, about 51 s
after the light went dark: the cue must survive many chunk-memory updates. Both decisions are
memory's: chance 1/3 x 1/3 = 1/9.

When the wait ends a go light comes on (white, left of the cue light). Without it
(``go_light=0``, the task before the forty-seventh attempt in BENCHMARKS.md) the wait is 31 s of
still frames whose end only a count of ticks tells: a temporal task on top of the two memories
(a policy trained on it touched no block at the end in 58 of 60 episodes, as on sequential with
rests longer than a chunk, "thirty-sixth attempt"). The paper's long-horizon task asks for
retention over many frames, not for timing a silent wait. The light alone did not bring the
touch back: the forty-seventh attempt's policies still failed the spatial half first. Every
episode's first 2 s are the same move to READY (the episodes part at frame 22), so training
start slots must walk past it (forty-eighth attempt: with 40 frames 36 of 60 pick the block up,
and after a correct return the last reach still lands between two blocks, whatever the cue).
That reach is blind: the light is on only in the first chunk write (tick 0), and on a backbone
pretrained on these frames the cue is 3 % of that write's variance (the block's pad 97 %); the
next write, as heavy whatever the EMA weight b, buries it, and from 12 s on no stage of the
policy names the cue (``remem-vla probe --task long_horizon --decision-tick 533 --curve ...``,
forty-ninth attempt).
"""
from __future__ import annotations

import math

import numpy as np

from remem_vla_ros.sim.tasks.common import COLORS, Option, READY, Task, ready, wait
from remem_vla_ros.sim.tasks.spatial import (
    PAD_XY, SPATIAL_STEPS, add_spatial, spatial_end, spatial_failure, spatial_observe, spatial_plan)
from remem_vla_ros.sim.tasks.visual import (
    LIGHT_RADIUS, ORDERS, add_visual, visual_end, visual_failure, visual_touch)
from remem_vla_ros.sim.world import Light, World

TAIL_S = 1.0        # the evaluation runs this long after the expert's last waypoint
# Left of the cue light, clear of the pads, blocks and button in the third-person view.
GO_XY = (0.45, -0.38)
GO_COLOR = (245, 245, 245)


class LongHorizon(Task):
    name = 'long_horizon'
    memory = 'the cue colour for a minute and where the block started (long-term memory)'
    options = (Option('cue', 'colour the light shows', choices=tuple(COLORS)),
               Option('order', 'cue-block colours in the slots', choices=ORDERS),
               Option('start_pad', 'pad the block starts on', choices=tuple(PAD_XY)),
               Option('cue_s', 'seconds the light is on', kind=float, bounds=(0.2, 10.0),
                      default=2.0),
               Option('duration_s', 'episode length, s', kind=float, bounds=(20.0, 300.0),
                      default=60.0),
               Option('go_light', '1: a go light comes on when the arm is to leave READY for '
                      'the touch; 0: no go light, the arm leaves after a silent wait', kind=int,
                      bounds=(0, 1), default=1))

    def build(self, rng, options):
        world = World()
        add_spatial(world, options['start_pad'])
        add_visual(world, options['cue'], options['order'], options['cue_s'])
        # The arm leaves READY so that the touch and the return end TAIL_S before the episode.
        go_s = options['duration_s'] - TAIL_S - sum(w.seconds for w in _touch(
            options['order'], options['cue']))
        if options['go_light']:
            world.lights.append(Light('go', np.array(GO_XY), GO_COLOR, math.inf, LIGHT_RADIUS,
                                      on_at_s=go_s))
        instruction = ('remember the colour of the light, put the block back where it was, '
                       'then touch the block of that colour')
        return world, instruction, {**options, **SPATIAL_STEPS, 'go_s': go_s}

    def truth(self, info):
        return {'return_pad': info['start_pad'], 'color': info['cue']}

    def guess(self, info, rng):
        return {'return_pad': str(rng.choice(list(PAD_XY))),
                'color': str(rng.choice(list(COLORS)))}

    def plan(self, info, decisions):
        before = [*ready(seconds=2.0), *spatial_plan(info['start_pad'], decisions['return_pad']),
                  *ready()]
        after = _touch(info['order'], decisions['color'])
        idle = info['go_s'] - sum(w.seconds for w in before)
        if idle < 0:
            raise ValueError(f'task option duration_s must be at least '
                             f'{info["duration_s"] - idle:.1f} s for long_horizon')
        return [*before, *wait(READY, False, idle), *after]

    def observe(self, episode):
        spatial_observe(episode)

    def failure(self, episode):
        causes = [c for c in (spatial_failure(episode), visual_failure(episode)) if c]
        return '; '.join(causes)

    def progress(self, episode):
        return f'{spatial_end(episode)[0]}; {visual_end(episode)[0]}'

    def chance(self, info):
        return 1 / len(PAD_XY) / len(COLORS)


def _touch(order: str, color: str):
    """The end of the episode: touch the block of ``color``, back to READY, rest there."""
    return [*visual_touch(order, color), *ready(), *wait(READY, False, 1.0)]
