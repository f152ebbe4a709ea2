# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Episode timelines: events from task states, and `eval --timeline` writing them."""
import json

import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.sim.tasks.spatial import BUTTON_XY, PAD_XY
from remem_vla_ros.sim.timeline import Timeline


def state(t, closed=False, held=False, presses=(), block=(0.55, -0.2), tip=(0.5, 0.0, 0.2)):
    return {'time_s': t, 'tip': list(tip), 'gripper_closed': closed,
            'blocks': {'block': [*block, held]}, 'press_log': list(presses), 'touch_log': []}


def test_events_say_what_changed_and_where():
    timeline = Timeline(period_s=1.0)
    timeline.add(state(0.0))
    timeline.add(state(0.1))                                      # nothing new: not kept
    timeline.add(state(0.2, closed=True, held=True, tip=(0.55, -0.2, 0.02)))
    timeline.add(state(0.3, closed=True, held=True, presses=['button']))
    timeline.add(state(0.4, closed=False, block=(0.4, 0.0), tip=(0.4, 0.0, 0.03)))
    timeline.add(state(0.5, closed=True, tip=(0.43, -0.03, 0.02)))    # closes beside it
    assert [s['time_s'] for s in timeline.samples] == [0.0, 0.2, 0.3, 0.4, 0.5]
    assert [(e['time_s'], e['event']) for e in timeline.events()] == [
        (0.2, 'gripper closes'), (0.2, 'grasps block'), (0.3, 'presses button'),
        (0.4, 'gripper opens'), (0.4, 'releases block'), (0.5, 'gripper closes')]
    released = timeline.events()[4]
    assert released['block'] == [0.4, 0.0] and released['tip'] == [0.4, 0.0, 0.03]


def test_eval_writes_a_timeline_per_episode(tmp_path, capsys):
    out = tmp_path / 'timelines'
    assert main(['eval', '--policy', 'expert', '--task', 'spatial', '--episodes', '1',
                 '--task-option', 'start_pad=right', '--timeline', str(out),
                 '--no-progress']) == 0
    record = json.loads((out / 'spatial_0.json').read_text())
    assert record['title'] == 'spatial seed 0 (fast): success'
    # The spatial task: take the block from its pad to the centre, press, bring it back (the
    # open fingers touch the block on the way down to each grasp).
    record['events'] = [e for e in record['events'] if e['event'] != 'touches block']
    events = [e['event'] for e in record['events']]
    assert events == ['gripper closes', 'grasps block', 'gripper opens', 'releases block',
                      'presses button', 'gripper closes', 'grasps block', 'gripper opens',
                      'releases block']
    grasp = record['events'][1]
    assert grasp['tip'][2] < 0.05
    assert grasp['block'] == pytest.approx(PAD_XY['right'], abs=0.03)
    press = record['events'][4]
    assert press['tip'][:2] == pytest.approx(BUTTON_XY, abs=0.03)
    assert record['events'][-1]['block'] == pytest.approx(PAD_XY['right'], abs=0.035)
    assert (out / 'spatial_0.png').stat().st_size > 0


def test_a_plan_keeps_where_the_chunk_ends_and_where_it_first_moves_the_gripper():
    timeline = Timeline()
    tips = [(0.5, 0.01 * k, 0.1) for k in range(6)]
    timeline.add_plan(1.5, tips, [True, True, True, False, False, True])
    timeline.add_plan(3.0, tips, [False] * 6)
    # Planned with the gripper closed, a chunk open from its first step lets go there.
    timeline.add_plan(4.5, tips, [False] * 6, closed_before=True)
    timeline.add_plan(6.0, tips, [False] * 6, closed_before=False)
    opens, holds, at_once, stays_open = timeline.plans
    assert opens == {'time_s': 1.5, 'end_tip': [0.5, 0.05, 0.1],
                     'gripper_change': {'step': 3, 'closes': False, 'tip': [0.5, 0.03, 0.1]}}
    assert holds == {'time_s': 3.0, 'end_tip': [0.5, 0.05, 0.1]}
    assert at_once['gripper_change'] == {'step': 0, 'closes': False, 'tip': [0.5, 0.0, 0.1]}
    assert 'gripper_change' not in stays_open


def test_a_chunk_policy_s_timeline_has_its_executed_chunks(tmp_path):
    """The expert's own chunks, followed 15 ticks each: a plan every 1.5 s, and the one that
    lets go of the block on its way back plans that release over the right pad."""
    out = tmp_path / 'timelines'
    assert main(['eval', '--policy', 'expert-chunks', '--task', 'spatial', '--episodes', '1',
                 '--task-option', 'start_pad=right', '--timeline', str(out),
                 '--execute-ticks', '15', '--no-progress']) == 0
    record = json.loads((out / 'spatial_0.json').read_text())
    assert record['title'] == 'spatial seed 0 (fast): success'
    times = [p['time_s'] for p in record['plans']]
    assert times[:3] == pytest.approx([0.0, 1.5, 3.0], abs=0.01)
    releases = [p for p in record['plans']
                if 'gripper_change' in p and not p['gripper_change']['closes']]
    assert releases[-1]['gripper_change']['tip'][:2] == pytest.approx(PAD_XY['right'],
                                                                     abs=0.01)
