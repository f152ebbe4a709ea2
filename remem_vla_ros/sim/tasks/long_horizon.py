# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""long_horizon: visual then spatial memory in one 60 s episode (600 frames at 10 Hz).

The cue light shows a colour at the start; the arm then puts the block back where it was
(spatial), waits, and at the end touches the block of the cue's colour, about 55 s after the
light went dark: the cue must survive many chunk-memory updates. Both decisions are memory's:
chance 1/3 x 1/3 = 1/9.
"""
from __future__ import annotations

from remem_vla_ros.sim.tasks.common import COLORS, Option, READY, Task, ready, wait
from remem_vla_ros.sim.tasks.spatial import (
    PAD_XY, SPATIAL_STEPS, add_spatial, spatial_end, spatial_failure, spatial_observe, spatial_plan)
from remem_vla_ros.sim.tasks.visual import (
    ORDERS, add_visual, visual_end, visual_failure, visual_touch)
from remem_vla_ros.sim.world import World

TAIL_S = 1.0        # the evaluation runs this long after the expert's last waypoint


class LongHorizon(Task):
    name = 'long_horizon'
    memory = 'the cue colour for a minute and where the block started (long-term memory)'
    options = (Option('cue', 'colour the light shows', choices=tuple(COLORS)),
               Option('order', 'cue-block colours in the slots', choices=ORDERS),
               Option('start_pad', 'pad the block starts on', choices=tuple(PAD_XY)),
               Option('cue_s', 'seconds the light is on', kind=float, bounds=(0.2, 10.0),
                      default=2.0),
               Option('duration_s', 'episode length, s', kind=float, bounds=(20.0, 300.0),
                      default=60.0))

    def build(self, rng, options):
        world = World()
        add_spatial(world, options['start_pad'])
        add_visual(world, options['cue'], options['order'], options['cue_s'])
        instruction = ('remember the colour of the light, put the block back where it was, '
                       'then touch the block of that colour')
        return world, instruction, {**options, **SPATIAL_STEPS}

    def truth(self, info):
        return {'return_pad': info['start_pad'], 'color': info['cue']}

    def guess(self, info, rng):
        return {'return_pad': str(rng.choice(list(PAD_XY))),
                'color': str(rng.choice(list(COLORS)))}

    def plan(self, info, decisions):
        before = [*ready(seconds=2.0), *spatial_plan(info['start_pad'], decisions['return_pad']),
                  *ready()]
        after = [*visual_touch(info['order'], decisions['color']), *ready(),
                 *wait(READY, False, 1.0)]
        idle = info['duration_s'] - TAIL_S - sum(w.seconds for w in before + after)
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
