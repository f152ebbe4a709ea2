# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The memory tasks: every expert solves its task, the memoryless oracle scores at chance,
the frame at each memory decision is the same whatever memory should say, rendering is
deterministic, and bad options are clear errors."""
import math

import numpy as np
import pytest

from remem_vla_ros.sim.render import THIRD_PERSON, render, wrist_camera
from remem_vla_ros.sim.tasks import Expert, HOME, make_episode, READY, run_expert, TASKS
from remem_vla_ros.sim.tasks.common import PAUSE_S, PRESS_DWELL_S
from remem_vla_ros.sim.tasks.sequential import decision_times_s
from remem_vla_ros.sim.tasks.temporal import best_hazard
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
from remem_vla_ros.sim.world import fingertip


@pytest.fixture(scope='module')
def kinematics():
    return UR5Kinematics()


VARIANTS = {
    'spatial': [{'start_pad': p} for p in ('left', 'middle', 'right')],
    'temporal': [{'hold_s': h} for h in (1, 2, 3, 4, 6)],
    'episodic': [{'pushes': n} for n in (2, 3, 4, 5)],
    'visual': [{'cue': c, 'order': 'yellow,red,green'} for c in ('red', 'green', 'yellow')]
    + [{'delay_s': 0.0}, {'cue_s': 0.5}],
    'sequential': [{'order': o} for o in ('red,green,yellow', 'yellow,green,red')]
    + [{'pause_s': 4.0}, {'pause_s': 0.0}],
    'long_horizon': [{'cue': 'green', 'start_pad': 'right'}, {'duration_s': 90.0},
                     {'go_light': 0}],
}


@pytest.mark.parametrize('task', TASKS)
def test_the_expert_solves_every_variant(task, kinematics):
    episodes = [make_episode(task, seed) for seed in range(4)]
    episodes += [make_episode(task, 9, **options) for options in VARIANTS[task]]
    failures = [(e.seed, e.info, e.failure()) for e in episodes if not run_expert(e, kinematics,
                                                                                 fps=25.0)]
    assert not failures


def test_long_horizon_is_600_frames_at_10_hz(kinematics):
    expert = Expert(make_episode('long_horizon', 0), kinematics)
    assert expert.duration + 1.0 == pytest.approx(60.0)
    with pytest.raises(ValueError, match='duration_s must be at least'):
        make_episode('long_horizon', 0, duration_s=25)


@pytest.mark.parametrize('task', TASKS)
def test_the_memoryless_oracle_scores_at_chance(task, kinematics):
    n = 400 if task != 'long_horizon' else 200
    episodes = [make_episode(task, seed, memoryless=True) for seed in range(n)]
    rate = np.mean([run_expert(e, kinematics) for e in episodes])
    chance = float(np.mean([e.chance() for e in episodes]))
    # Within 3.3 standard errors (a two-sided 0.1 % test) of the task's chance level.
    assert abs(rate - chance) < 3.3 * math.sqrt(chance * (1 - chance) / n), (rate, chance)
    assert chance < 0.34


def test_chance_levels_are_the_best_a_memoryless_policy_can_do():
    assert make_episode('spatial', 0).chance() == pytest.approx(1 / 3)
    assert make_episode('sequential', 0).chance() == pytest.approx(1 / 27)
    assert make_episode('long_horizon', 0).chance() == pytest.approx(1 / 9)
    # Episodic: stop with p at each same-parity point; the 2nd such point: max (1-p)p = 1/4.
    assert make_episode('episodic', 0, pushes=3).chance() == pytest.approx(0.25)
    assert make_episode('episodic', 0, pushes=4).chance() == pytest.approx(4 / 27)
    # Temporal: the best geometric release beats every other hazard on a grid, and is small.
    p, best = best_hazard(3.0)
    window = range(26, 35)          # ticks in [2.55, 3.45] s
    for other in np.linspace(0.005, 0.5, 100):
        assert sum((1 - other) ** (k - 1) * other for k in window) <= best + 1e-6
    assert 0.08 < best < 0.14 and 0.02 < p < 0.06


def _frames_at(episode, t: float, kinematics, fps: float = 20.0):
    """Play the plan to time t in the kinematic world; both cameras then."""
    expert = Expert(episode, kinematics, fps)
    for k in range(int(round(t * fps)) + 1):
        q, closed = expert.at(k / fps)
        rotation, position = kinematics.tool0_transform(q)
        episode.world.step(rotation, position, closed, 1.0 / fps)
        episode.observe()
    rotation, position = kinematics.tool0_transform(q)
    return np.concatenate([render(episode.world, THIRD_PERSON, kinematics.link_points(q)),
                           render(episode.world, wrist_camera(rotation, position))], axis=1)


def _plan_time(episode, waypoints_from_end: int) -> float:
    return sum(w.seconds for w in episode.waypoints[:-waypoints_from_end])


def _same(a, b) -> bool:
    # Exactly equal but for anti-aliased edges of an object a fraction of a mm away.
    return float(np.abs(a.astype(int) - b.astype(int)).mean()) < 0.05


def test_the_frame_cannot_tell_what_memory_must(kinematics):
    """At each memory decision, instances whose right answers differ look the same."""
    # spatial: about to return the block: the start pad is not in view any more.
    a, b = (make_episode('spatial', 0, start_pad=p) for p in ('left', 'right'))
    t = _plan_time(a, 4)
    assert _same(_frames_at(a, t, kinematics), _frames_at(b, t, kinematics))
    # visual: about to touch: the light is dark whatever it showed.
    a, b = (make_episode('visual', 0, cue=c, order='red,green,yellow') for c in ('red', 'green'))
    t = _plan_time(a, 6)
    assert _same(_frames_at(a, t, kinematics), _frames_at(b, t, kinematics))
    # long horizon: the return (cue aside), then the touch, 55 s after the light went dark.
    def long(cue, start):
        return make_episode('long_horizon', 0, cue=cue, start_pad=start, order='red,green,yellow')
    a, b = long('red', 'left'), long('red', 'middle')
    t = _plan_time(a, 12)
    assert _same(_frames_at(a, t, kinematics), _frames_at(b, t, kinematics))
    a, b = long('red', 'left'), long('yellow', 'left')
    t = _plan_time(a, 6)
    assert t > 50 and _same(_frames_at(a, t, kinematics), _frames_at(b, t, kinematics))
    # temporal: as the 2 s instruction is about to release, the 3 s one's frame is the same.
    a, b = (make_episode('temporal', 0, hold_s=h) for h in (2, 3))
    t = sum(w.seconds for w in a.waypoints[:5]) - 0.05
    assert _same(_frames_at(a, t, kinematics), _frames_at(b, t, kinematics))
    # episodic: pausing after 0 and after 2 pushes looks the same.
    def mid_pause(episode, k):
        """The middle of the arm's k-th pause at READY (before its k-th decision)."""
        ends = np.cumsum([w.seconds for w in episode.waypoints])
        pauses = [i for i, w in enumerate(episode.waypoints)
                  if w.tip == READY and w.seconds == PAUSE_S]
        return float(ends[pauses[k]] - PAUSE_S / 2)
    e = make_episode('episodic', 0, pushes=3)
    after_0 = _frames_at(make_episode('episodic', 0, pushes=3), mid_pause(e, 0), kinematics)
    after_2 = _frames_at(e, mid_pause(e, 2), kinematics)
    assert e.info['crossings'] == 2 and _same(after_0, after_2)
    # sequential: pausing before the first and before the second press looks the same.
    e = make_episode('sequential', 0)
    first = _frames_at(make_episode('sequential', 0), mid_pause(e, 0), kinematics)
    second = _frames_at(e, mid_pause(e, 1), kinematics)
    assert e.world.press_log == e.info['order'].split(',')[:1] and _same(first, second)


def test_what_memory_needs_is_visible_when_it_happens(kinematics):
    """The cue and the start are in view at the start (else no policy could solve it)."""
    red, green = (make_episode('visual', 0, cue=c, order='red,green,yellow')
                  for c in ('red', 'green'))
    assert not _same(_frames_at(red, 0.5, kinematics), _frames_at(green, 0.5, kinematics))
    left, right = (make_episode('spatial', 0, start_pad=p) for p in ('left', 'right'))
    assert not _same(_frames_at(left, 0.2, kinematics), _frames_at(right, 0.2, kinematics))


def test_ik_reaches_every_waypoint_on_one_branch(kinematics):
    for task in TASKS:
        expert = Expert(make_episode(task, 0), kinematics)
        qs = np.array([q for _, q, _ in expert.keyframes])
        assert np.abs(np.diff(qs, axis=0)).max() < 1.5, task   # no branch flips
        np.testing.assert_allclose(qs[0], HOME)


def test_sequential_pause_s_is_the_rest_before_every_press(kinematics):
    short, long = (Expert(make_episode('sequential', 0, order='red,green,yellow', pause_s=p),
                          kinematics) for p in (PAUSE_S, 4.0))
    # Four rests at READY (one before each press, one after the last) grow by 3.5 s each.
    assert long.duration - short.duration == pytest.approx(4 * (4.0 - PAUSE_S))
    rests = [w.seconds for w in make_episode('sequential', 0, pause_s=4.0).waypoints
             if w.tip == READY and w.seconds == 4.0]
    assert len(rests) == 4
    with pytest.raises(ValueError, match=r'pause_s must be in \[0, 30\], got -1'):
        make_episode('sequential', 0, pause_s=-1)


@pytest.mark.parametrize('pause', [PAUSE_S, 2.0, 4.0])
def test_sequential_decision_times_are_when_the_expert_leaves_ready(pause, kinematics):
    """The read-out probe labels a tick by the presses before it: the decision times must be
    the expert's, resting at READY until then and moving right after."""
    expert = Expert(make_episode('sequential', 0, pause_s=pause), kinematics)

    def off_ready(t: float) -> float:
        return float(np.linalg.norm(fingertip(*kinematics.tool0_transform(expert.at(t)[0]))
                                    - np.array(READY)))
    times = decision_times_s(pause)
    assert len(times) == 3
    for t in times:
        assert off_ready(t - pause) < 1e-3 and off_ready(t) < 1e-3, t
        assert off_ready(t + 0.3) > 0.01, t
    assert [round(t * 10) for t in decision_times_s()] == [20, 65, 110]   # the 0.5 s default
    assert [round(t * 10) for t in decision_times_s(4.0)] == [55, 135, 215]


def test_temporal_holds_are_measured_as_planned(kinematics):
    for hold in (2, 3, 4):
        episode = make_episode('temporal', 0, hold_s=hold)
        run_expert(episode, kinematics, fps=125.0)
        assert episode.world.button('button').holds == [pytest.approx(hold, abs=0.02)]


@pytest.mark.parametrize('task', ['spatial', 'sequential'])
def test_a_plain_press_stays_down_for_several_10_hz_frames(task, kinematics):
    # Run at the demos' 10 Hz: the button is down at least 0.5 s (it was 0.3 s, a dip the
    # policies did not learn).
    episode = make_episode(task, 0)
    run_expert(episode, kinematics, fps=10.0)
    holds = [h for b in episode.world.buttons for h in b.holds]
    assert holds and min(holds) >= PRESS_DWELL_S + 0.1 - 1e-6, holds


@pytest.mark.parametrize('task', TASKS)
def test_rendering_is_deterministic(task, kinematics):
    a = _frames_at(make_episode(task, 3), 1.0, kinematics)
    b = _frames_at(make_episode(task, 3), 1.0, kinematics)
    assert a.shape == (256, 512, 3) and a.dtype == np.uint8 and np.array_equal(a, b)


def test_the_block_is_visible_in_the_third_person_view(kinematics):
    episode = make_episode('spatial', 3, start_pad='left')
    rotation, position = kinematics.tool0_transform(HOME)
    episode.world.step(rotation, position, False, 0.1)
    image = render(episode.world, THIRD_PERSON, kinematics.link_points(HOME))
    blue = (image[..., 2] > 180) & (image[..., 0] < 80)
    assert blue.sum() > 20


def test_long_horizon_go_light_comes_on_as_the_expert_leaves_ready(kinematics):
    """The end of the wait is in view (go_light=1, the default) or only countable (0); the
    expert leaves READY at the same moment either way."""
    lit, silent = (make_episode('long_horizon', 0, go_light=g) for g in (1, 0))
    go_s = lit.info['go_s']
    assert go_s == pytest.approx(53.3) and silent.info['go_s'] == go_s
    assert [w.seconds for w in lit.waypoints] == [w.seconds for w in silent.waypoints]
    leave_s = _plan_time(lit, 6)          # the touch is the plan's last six waypoints
    assert leave_s == pytest.approx(go_s) and lit.waypoints[-7].tip == READY
    # The wait's frames are alike to its end, but for the go light when it comes on.
    early, late, lit = (make_episode('long_horizon', 0) for _ in range(3))
    assert _same(_frames_at(early, go_s - 20, kinematics),
                 _frames_at(late, go_s - 0.2, kinematics))
    go = late.world.lights[-1]
    assert go.name == 'go' and late.world.light_color(go) == go.off_color
    _frames_at(lit, go_s + 0.1, kinematics)
    go = lit.world.lights[-1]
    assert lit.world.light_color(go) == (245, 245, 245)
    shown = render(lit.world, THIRD_PERSON)
    go.on_at_s = math.inf
    assert not _same(shown, render(lit.world, THIRD_PERSON))
    assert [light.name for light in silent.world.lights] == ['cue']
    with pytest.raises(ValueError, match=r'go_light must be in \[0, 1\], got 2'):
        make_episode('long_horizon', 0, go_light=2)


def test_bad_task_options_are_clear_errors():
    with pytest.raises(ValueError, match='unknown task'):
        make_episode('juggling', 0)
    with pytest.raises(ValueError, match=r"start_pad must be one of \['left'"):
        make_episode('spatial', 0, start_pad='top')
    with pytest.raises(ValueError, match='has no option colour; its options: cue, cue_s'):
        make_episode('visual', 0, colour='red')
    with pytest.raises(ValueError, match=r'hold_s must be in \[1, 8\], got 20'):
        make_episode('temporal', 0, hold_s=20)
    with pytest.raises(ValueError, match="hold_s must be int, got '2.5'"):
        make_episode('temporal', 0, hold_s='2.5')
    with pytest.raises(ValueError, match='order must be one of'):
        make_episode('sequential', 0, order='red,red,green')


def test_every_instruction_fits_the_tiny_backbone():
    from remem_vla_ros.model.config import preset
    limit = preset('tiny').backbone.max_instruction_bytes
    for task in TASKS:
        for seed in range(6):
            assert len(make_episode(task, seed).instruction.encode()) <= limit, task


def test_a_wrong_spatial_return_names_where_the_block_went(kinematics):
    """A wrong memory (the block on another pad) reads apart from a lost block (on no pad)."""
    import re
    wrong = next(e for e in (make_episode('spatial', s, memoryless=True) for s in range(30))
                 if not run_expert(e, kinematics))
    match = re.fullmatch(r'block not back on the (\w+) pad: on the (\w+) pad', wrong.failure())
    assert match and match[1] == wrong.info['start_pad'] and match[2] != match[1]
    block = wrong.world.block('block')
    block.xy = np.array([0.1, 0.4])
    assert wrong.failure() == (f'block not back on the {wrong.info["start_pad"]} pad: '
                               'at (0.10, 0.40), on no pad')
