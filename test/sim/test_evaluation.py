# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""fast-mode closed-loop evaluation: through the JTC emulation every expert solves its task and
the memoryless oracle does what its plan does; a checkpoint runs through PolicyRunner +
PolicyController; bad options are refused before any work."""
import json

import numpy as np
import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.sim.evaluation import (
    by_answer, by_progress, evaluate, Outcome, wilson_interval)
from remem_vla_ros.sim.tasks import answer_label, make_episode, run_expert, TASKS
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
from tiny_checkpoint import tiny_checkpoint


def test_the_expert_solves_the_task_through_the_controller(tmp_path, capsys):
    assert main(['eval', '--policy', 'expert', '--task', 'spatial', '--episodes', '3',
                 '--json', str(tmp_path / 'expert.json'), '--no-progress']) == 0
    result = json.loads((tmp_path / 'expert.json').read_text())
    assert result['success_rate'] == 1.0 and len(result['outcomes']) == 3
    assert result['chance'] == pytest.approx(1 / 3, abs=1e-4)
    assert (tmp_path / 'expert.png').stat().st_size > 0


@pytest.mark.parametrize('task', TASKS)
def test_every_expert_succeeds_in_fast_mode(task):
    result = evaluate(task, 3, 'expert', progress=False)
    assert result['success_rate'] == 1.0, result['outcomes']


@pytest.mark.parametrize('task', TASKS)
def test_the_experts_own_chunks_solve_every_task_through_the_checkpoint_path(task):
    """The demos' action chunks, through PolicyController (ruckig smoothing, safety gates,
    gripper commander) with its default settings, must solve the task: otherwise no checkpoint
    can, however well it fits its demos. At the old 2 rad/s^2 and 20 rad/s^3 limits they solved
    none (the arm cut corners and pushed the block away)."""
    result = evaluate(task, 2 if task != 'long_horizon' else 1, 'expert-chunks', seed=100_000,
                      progress=False)
    assert result['success_rate'] == 1.0, result['outcomes']


def test_the_expert_chunks_fail_where_the_smoothing_cannot_follow_them(monkeypatch):
    """The check above can fail: with the old, tighter limits the same chunks do not solve."""
    import remem_vla_ros.control.controller as controller
    from remem_vla_ros.control.smoothing import SmoothingConfig
    tight = controller.ControllerConfig
    monkeypatch.setattr(controller, 'ControllerConfig', lambda **given: tight(**{
        **given, 'smoothing': SmoothingConfig(max_acceleration=2.0, max_jerk=20.0)}))
    result = evaluate('spatial', 1, 'expert-chunks', seed=100_000, progress=False)
    assert result['success_rate'] == 0.0


@pytest.mark.parametrize('pushes', [2, 3])
def test_an_episodic_policy_that_pushes_once_too_often_fails_within_the_episode(
        pushes, kinematics):
    """A policy's episodic episode leaves room for one more push: the demo's length alone
    ended the episode before another crossing, so a policy that never stops pushing scored
    as if it had counted (BENCHMARKS.md, forty-second attempt). Here the expert's chunks for
    one push more, through the checkpoint path."""
    from remem_vla_ros.sim.evaluation import (
        _ExpertChunks, episode_duration, run_episode, TAIL_S)
    from remem_vla_ros.sim.tasks import Expert
    seed = 100_000
    demo_s = Expert(make_episode('episodic', seed, pushes=pushes), kinematics).duration + TAIL_S
    assert episode_duration('episodic', seed, {'pushes': pushes}, kinematics) > demo_s + 4.9

    def one_too_many(**given):
        runner = _ExpertChunks(make_episode('episodic', seed, pushes=pushes + 1), kinematics)
        return run_episode('episodic', seed, 'one-too-many', {'pushes': pushes}, runner,
                           kinematics, **given)

    assert one_too_many(max_duration_s=demo_s).success          # the deadline counted
    outcome = one_too_many()
    assert not outcome.success
    assert outcome.cause == f'pushed across {pushes + 1} times instead of {pushes}'


@pytest.mark.parametrize('task', TASKS)
def test_the_memoryless_oracle_in_fast_mode_matches_its_plan(task, kinematics):
    """Through the JTC emulation the oracle does what its plan does in the kinematic world
    (where test_tasks shows it scores at chance), seed by seed, with the task's causes."""
    n = 8 if task != 'long_horizon' else 3
    result = evaluate(task, n, 'memoryless-oracle', seed=100, progress=False)
    planned = [run_expert(make_episode(task, 100 + e, memoryless=True), kinematics)
               for e in range(n)]
    assert [o['success'] for o in result['outcomes']] == planned
    assert all(bool(o['cause']) != o['success'] for o in result['outcomes'])


def test_a_checkpoint_runs_closed_loop(tmp_path):
    path = tiny_checkpoint(tmp_path / 'ckpt')
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.sim.evaluation import run_episode
    outcome = run_episode('spatial', 0, 'checkpoint', runner=PolicyRunner(path),
                          max_duration_s=2.0)
    assert outcome.success is False and outcome.cause == 'block never picked up'


def test_each_episode_draws_its_own_noise_and_a_seed_replays_exactly(tmp_path):
    # Spatial episodes of one start pad render identically, so only the noise tells them apart.
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.sim.evaluation import run_episode
    runner = PolicyRunner(tiny_checkpoint(tmp_path / 'ckpt'))
    chunks = {}
    for seed in (100000, 100006, 100000):           # the same (left) start pad
        ticks = []
        run_episode('spatial', seed, 'checkpoint', runner=runner, max_duration_s=0.3,
                    on_tick=lambda t, frames, result, r: ticks.append(result.chunk))
        chunks.setdefault(seed, []).append(np.array(ticks[0]))
    assert make_episode('spatial', 100000).info == make_episode('spatial', 100006).info
    np.testing.assert_array_equal(chunks[100000][0], chunks[100000][1])
    assert not np.allclose(chunks[100000][0], chunks[100006][0])


def test_ddim_steps_reach_the_sampler_and_bad_ones_are_refused(tmp_path, capsys, monkeypatch):
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.model.diffusion import NoiseSchedule
    checkpoint = str(tiny_checkpoint(tmp_path / 'ckpt'))     # 100 DDPM timesteps, samples 2
    used = []
    sample = NoiseSchedule.sample

    def spy(self, *args, **kwargs):
        used.append(kwargs['steps'] if 'steps' in kwargs else args[2])
        return sample(self, *args, **kwargs)

    monkeypatch.setattr(NoiseSchedule, 'sample', spy)
    command = ['eval', '--checkpoint', checkpoint, '--task', 'spatial', '--episodes', '1',
               '--max-duration', '0.25', '--no-progress']
    assert main(command + ['--ddim-steps', '7']) == 0
    assert main(command) == 0
    assert used == [7, 7, 7, 2, 2, 2]           # three ticks in 0.25 s at 10 Hz, each run
    for steps in ('0', '101'):
        assert main(command + ['--ddim-steps', steps, '--json', str(tmp_path / 'r.json')]) == 2
        assert f'--ddim-steps must be in [1, 100] (the checkpoint\'s DDPM timesteps), got ' \
            f'{steps}' in capsys.readouterr().err
        assert not (tmp_path / 'r.json').exists()
    with pytest.raises(ValueError, match=r'ddim_steps must be in \[1, 100\]'):
        PolicyRunner(checkpoint, ddim_steps=101)


def test_commands_reach_the_arm_a_command_latency_after_the_observation():
    """Fast mode with policy_node's forward pass played in real time: the arm, at rest at home,
    first moves once the first tick's trajectory arrives, 0.1 s after the observation; with
    the chunks kept on the observation's clock the expert's chunks still solve the task."""
    from remem_vla_ros.sim.evaluation import run_episode

    def first_motion(latency):
        moved = []

        def observer(t, state, scene):
            if not moved and np.abs(state.positions[:6] - start).max() > 1e-6:
                moved.append(t)
        outcome = run_episode('spatial', 100_000, 'expert-chunks', observer=observer,
                              command_latency_s=latency, execute_ticks=15)
        return moved[0], outcome

    from remem_vla_ros.sim.mock_arm import MockArm, MockArmConfig
    start = MockArm(MockArmConfig()).step(0.0).positions[:6]
    on_time, outcome = first_motion(0.0)
    assert on_time < 0.05 and outcome.success
    late, outcome = first_motion(0.1)
    assert 0.1 <= late < 0.15
    assert outcome.success, outcome.cause
    with pytest.raises(ValueError, match='command_latency_s must be >= 0'):
        run_episode('spatial', 0, 'expert-chunks', command_latency_s=-0.1)


@pytest.mark.parametrize('paired', [True, False])
def test_frames_a_camera_period_old_come_with_the_state_they_show(monkeypatch, paired):
    """Fast mode with policy_node's cameras played: each tick's frames were captured 32 ms (4
    control steps) before it. Paired by stamp, the model's joint state is the arm's at the
    capture, as bag2dataset paired them in training; unpaired, the newest one at the tick."""
    import math

    from remem_vla_ros.sim import evaluation
    from remem_vla_ros.sim.evaluation import CONTROL_HZ, POLICY_HZ, run_episode
    given, arm = [], []
    infer = evaluation._ExpertChunks.infer

    def recording_infer(self, images, state=None, want_pop=False):
        given.append(np.asarray(state[:6]).copy())
        return infer(self, images, state, want_pop)
    monkeypatch.setattr(evaluation._ExpertChunks, 'infer', recording_infer)
    outcome = run_episode('spatial', 100_000, 'expert-chunks', execute_ticks=15,
                          observer=lambda t, state, scene: arm.append(state.positions[:6].copy()),
                          frame_age_s=0.032, pair_by_stamp=paired)
    assert outcome.success, outcome.cause
    # The tick at step k sees the arm as stepped at k - 1; the capture 4 steps earlier.
    moving = 0
    for n in range(1, len(given)):
        k = math.ceil(n * CONTROL_HZ / POLICY_HZ - 1e-6)
        expected = arm[k - 5] if paired else arm[k - 1]
        np.testing.assert_allclose(given[n], expected, atol=1e-12, err_msg=f'tick {n}')
        moving += np.abs(arm[k - 5] - arm[k - 1]).max() > 1e-4
    assert moving > len(given) / 4            # the two differ while the arm moves
    with pytest.raises(ValueError, match=r'frame_age_s must be in \[0, 0.1\)'):
        run_episode('spatial', 0, 'expert-chunks', frame_age_s=0.1)


def test_a_random_schedule_phase_is_drawn_per_episode_from_its_seed(monkeypatch, kinematics):
    """'random' shifts each episode's first chunk by 0 to execute_ticks - 1 ticks, the same for
    the same seed; 'locked' never shifts; either way the expert's chunks still succeed."""
    from remem_vla_ros.control.controller import PolicyController
    from remem_vla_ros.sim.evaluation import run_episode
    shifts = []
    monkeypatch.setattr(PolicyController, 'shift_schedule',
                        lambda self, ticks: shifts.append(ticks))
    for seed in [*range(8), 3]:
        run_episode('spatial', seed, 'expert-chunks', None, kinematics=kinematics,
                    max_duration_s=0.2, execute_ticks=15, schedule_phase='random')
    assert all(0 <= s < 15 for s in shifts) and len(set(shifts)) > 2
    assert shifts[-1] == shifts[3]
    run_episode('spatial', 0, 'expert-chunks', None, kinematics=kinematics, max_duration_s=0.2,
                execute_ticks=15)
    assert len(shifts) == 9                    # locked, the default: no shift
    monkeypatch.undo()
    outcome = run_episode('episodic', 100_000, 'expert-chunks', None, kinematics=kinematics,
                          execute_ticks=15, schedule_phase='random')
    assert outcome.success, outcome.cause
    with pytest.raises(ValueError, match=r"schedule_phase must be one of \('locked', 'random'\)"):
        run_episode('spatial', 0, 'expert-chunks', schedule_phase='drifting')


def test_a_schedule_phase_for_a_scripted_policy_is_refused(tmp_path, capsys):
    command = ['eval', '--policy', 'expert', '--task', 'spatial', '--schedule-phase',
               'random', '--json', str(tmp_path / 'r.json'), '--no-progress']
    assert main(command) == 2
    assert '--schedule-phase is for a checkpoint or expert-chunks (the scripted expert follows ' \
        'no chunk schedule)' in capsys.readouterr().err
    assert not (tmp_path / 'r.json').exists()


# A fast-mode emulation flag, a good value, a bad one, and the refusal's message.
EMULATIONS = [('--command-latency', '0.1', '-0.1',
               '--command-latency S >= 0 is for a checkpoint or expert-chunks in --mode fast'),
              ('--frame-age', '0.03', '0.1',
               '--frame-age S in [0, 0.1) is for a checkpoint or expert-chunks in --mode fast')]


@pytest.mark.parametrize('flag, good, bad, message', EMULATIONS)
@pytest.mark.parametrize('why', ['ros mode', 'bad value', 'expert policy'])
def test_a_fast_mode_emulation_outside_fast_mode_checkpoints_is_refused(
        tmp_path, capsys, flag, good, bad, message, why):
    extra = {'ros mode': ['--mode', 'ros'], 'bad value': [flag, bad],
             'expert policy': ['--policy', 'expert']}[why]
    command = ['eval', '--policy', 'expert-chunks', '--task', 'spatial', flag, good,
               '--json', str(tmp_path / 'r.json'), '--no-progress']
    assert main(command + extra) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'r.json').exists()


@pytest.mark.parametrize('extra', [['--policy', 'checkpoint', '--checkpoint', 'ckpt'],
                                   ['--policy', 'expert', '--mode', 'ros']])
def test_stamp_trajectories_outside_a_ros_mode_checkpoint_is_refused(tmp_path, capsys, extra):
    command = ['eval', '--task', 'spatial', '--stamp-trajectories', '--json',
               str(tmp_path / 'r.json'), '--no-progress']
    assert main(command + extra) == 2
    assert "sets policy_node's parameter: a checkpoint in --mode ros" in capsys.readouterr().err
    assert not (tmp_path / 'r.json').exists()


@pytest.fixture(scope='module')
def kinematics():
    return UR5Kinematics()


def test_wilson_interval():
    low, high = wilson_interval(10, 10)
    assert 0.69 < low < 0.73 and high == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def _outcome(task, seed, success, **options):
    return Outcome(seed, success, '' if success else 'wrong', 1.0,
                   {'info': make_episode(task, seed, **options).info})


def test_successes_are_counted_per_answer_memory_must_give():
    outcomes = [_outcome('spatial', 0, True, start_pad='left'),
                _outcome('spatial', 1, False, start_pad='right'),
                _outcome('spatial', 2, False, start_pad='left'),
                _outcome('spatial', 3, True, start_pad='right'),
                _outcome('spatial', 4, True, start_pad='right')]
    assert by_answer('spatial', outcomes) == {
        'return_pad=left': {'episodes': 2, 'successes': 1},
        'return_pad=right': {'episodes': 3, 'successes': 2}}
    # A list answer reads as one text; no answer repeating says nothing per answer.
    order = 'green,red,yellow'
    assert answer_label('sequential', make_episode('sequential', 0, order=order).info) \
        == f'presses={order}'
    assert by_answer('spatial', [_outcome('spatial', 0, True, start_pad=pad)
                                 for pad in ('left', 'middle', 'right')]) is None


def _sequential_end(seed, pressed, order='red,green,yellow'):
    episode = make_episode('sequential', seed, order=order)
    episode.world.press_log = list(pressed)
    return Outcome(seed, pressed == order.split(','), '', 1.0,
                   {'info': episode.info, 'progress': episode.progress()})


def test_sequential_episodes_are_counted_by_how_far_they_got():
    ends = [['red', 'green', 'yellow'], ['red', 'green', 'yellow'], [], ['red', 'green'],
            ['red', 'red', 'green'], ['green'], ['red', 'green', 'yellow', 'red']]
    outcomes = [_sequential_end(seed, pressed) for seed, pressed in enumerate(ends)]
    assert by_progress(outcomes) == {
        '3 right': 2, 'pressed nothing': 1, '2 right, then stopped': 1,
        '1 right, then a wrong press': 1, '0 right, then a wrong press': 1,
        '3 right, then pressed again': 1}
    # Outcomes without labels (a task that gives none) say nothing, not one label for all.
    assert by_progress([_outcome('temporal', 0, True)]) is None


def _temporal_end(presses, holds, held_now=False):
    episode = make_episode('temporal', 0, hold_s=3)
    button = episode.world.button('button')
    button.presses, button.holds, button.pressed = presses, list(holds), held_now
    return episode.progress()


def test_temporal_episodes_are_labelled_by_how_the_hold_ended():
    assert _temporal_end(0, []) == 'never pressed'
    assert _temporal_end(1, [3.2]) == 'held for the instructed time'
    assert _temporal_end(1, [2.5]) == 'released early'
    assert _temporal_end(1, [3.5]) == 'released late'
    assert _temporal_end(1, [], held_now=True) == 'still held at the end'
    assert _temporal_end(2, [1.0], held_now=True) == 'pressed more than once'


@pytest.mark.parametrize('pushes, crossings, label', [
    (2, 2, 'pushed the instructed times'), (3, 3, 'pushed the instructed times'),
    (3, 2, '1 push short'), (3, 0, '3 pushes short'), (2, 3, '1 push too many'),
    (2, 5, '3 pushes too many')])
def test_episodic_episodes_are_labelled_by_how_far_off_the_count_is(pushes, crossings, label):
    episode = make_episode('episodic', 0, pushes=pushes)
    episode.info['crossings'] = crossings
    assert episode.progress() == label


@pytest.mark.parametrize('task, policy, win, losses', [
    ('spatial', 'expert', 'back on its pad', set()),
    ('spatial', 'memoryless-oracle', 'back on its pad', {'on another pad'}),
    ('visual', 'memoryless-oracle', "the cue's block touched first",
     {'another colour touched first'}),
    ('temporal', 'expert', 'held for the instructed time', set()),
    ('temporal', 'memoryless-oracle', 'held for the instructed time',
     {'released early', 'released late'}),
    ('episodic', 'expert', 'pushed the instructed times', set()),
])
def test_episodes_are_labelled_by_their_end(task, policy, win, losses):
    """The expert does the task; the memoryless oracle does every step but guesses the answer
    (a pad, a colour, when to release), so a loss is a wrong answer, never a step left undone."""
    result = evaluate(task, 6, policy, seed=0, progress=False)
    counts = result['by_progress']
    assert set(counts) <= {win, *losses} and sum(counts.values()) == 6
    assert counts.get(win, 0) == sum(o['success'] for o in result['outcomes'])


def test_an_episode_nothing_was_done_in_is_labelled_by_its_first_step_left_undone():
    spatial = make_episode('spatial', 0)
    assert spatial.progress() == 'never picked up'
    assert spatial.failure() == 'block never picked up'
    spatial.info['picked_up'] = True
    assert spatial.progress() == 'picked up, never placed at the centre'
    assert spatial.failure() == 'block never placed at the centre'
    spatial.info['visited_centre'] = True
    assert spatial.progress() == 'button not pressed'
    assert make_episode('visual', 0).progress() == 'no coloured block touched'
    assert make_episode('long_horizon', 0).progress() == \
        'never picked up; no coloured block touched'
    assert make_episode('sequential', 0).progress() == 'pressed nothing'
    assert make_episode('temporal', 0).progress() == 'never pressed'
    assert make_episode('episodic', 0, pushes=2).progress() == '2 pushes short'


@pytest.mark.parametrize('seconds, label', [
    (2.0, 'never picked up'), (4.0, 'picked up, never placed at the centre')])
def test_a_spatial_episode_cut_short_tells_a_missed_grasp_from_a_block_not_yet_placed(
        seconds, label):
    """The expert's chunks reach the block after 2 s and carry it for about 2 s more."""
    from remem_vla_ros.sim.evaluation import run_episode
    outcome = run_episode('spatial', 0, 'expert-chunks', max_duration_s=seconds)
    assert outcome.state['progress'] == label and not outcome.success


def test_eval_prints_and_writes_how_far_sequential_episodes_got(tmp_path, capsys):
    assert main(['eval', '--policy', 'memoryless-oracle', '--task', 'sequential', '--episodes',
                 '3', '--json', str(tmp_path / 'r.json'), '--no-progress']) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    written = json.loads((tmp_path / 'r.json').read_text())
    assert printed['by_progress'] == written['by_progress']
    assert sum(written['by_progress'].values()) == 3
    # The oracle guesses three presses: a win is '3 right', a loss one wrong press at least.
    wins = sum(o['success'] for o in written['outcomes'])
    assert written['by_progress'].get('3 right', 0) == wins
    assert all(label == '3 right' or label.endswith('then a wrong press')
               for label in written['by_progress'])


def test_eval_prints_and_writes_successes_per_answer(tmp_path, capsys):
    assert main(['eval', '--policy', 'memoryless-oracle', '--task', 'spatial', '--episodes', '6',
                 '--json', str(tmp_path / 'r.json'), '--no-progress']) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    written = json.loads((tmp_path / 'r.json').read_text())
    assert printed['by_answer'] == written['by_answer']
    groups = written['by_answer']
    assert set(groups) <= {f'return_pad={p}' for p in ('left', 'middle', 'right')}
    assert sum(g['episodes'] for g in groups.values()) == 6
    assert sum(g['successes'] for g in groups.values()) == \
        sum(o['success'] for o in written['outcomes'])


def test_bad_task_options_are_refused_before_any_work(tmp_path, capsys):
    assert main(['eval', '--policy', 'expert', '--task', 'visual', '--task-option',
                 'colour=red', '--json', str(tmp_path / 'r.json'), '--no-progress']) == 2
    assert 'task visual has no option colour' in capsys.readouterr().err
    assert not (tmp_path / 'r.json').exists()
    assert main(['eval', '--policy', 'expert', '--task', 'temporal', '--task-option',
                 'hold_s']) == 2
    assert "'hold_s' is not key=value" in capsys.readouterr().err
    assert main(['eval', '--policy', 'expert-chunks', '--task', 'spatial', '--mode', 'ros',
                 '--json', str(tmp_path / 'r.json')]) == 2
    assert 'fast only' in capsys.readouterr().err and not (tmp_path / 'r.json').exists()
    assert main(['eval', '--policy', 'expert-chunks', '--task', 'spatial', '--execute-ticks',
                 '0', '--json', str(tmp_path / 'r.json')]) == 2
    assert '--execute-ticks must be >= 1' in capsys.readouterr().err
    assert not (tmp_path / 'r.json').exists()
    # A checkpoint directory that is not one (a typo in the step number) is one line, no trace.
    for mode in ('fast', 'ros'):
        assert main(['eval', '--checkpoint', str(tmp_path / 'step-00012000'), '--task',
                     'spatial', '--mode', mode, '--json', str(tmp_path / 'r.json')]) == 1
        assert capsys.readouterr().err.strip().splitlines() == [
            f'remem-vla eval: {tmp_path / "step-00012000"} is not a checkpoint: config.json '
            'not found']
        assert not (tmp_path / 'r.json').exists()


@pytest.mark.parametrize('task', ['spatial', 'temporal'])
def test_the_expert_chunks_also_solve_when_each_is_followed_for_a_second(task, capsys):
    """execute_ticks=10: the gripper comes from the followed chunk's rows, the arm follows one
    chunk for 1 s; a demo-perfect policy still solves the task."""
    assert main(['eval', '--policy', 'expert-chunks', '--task', task, '--episodes', '1',
                 '--seed', '100000', '--execute-ticks', '10', '--no-progress']) == 0
    assert json.loads(capsys.readouterr().out)['success_rate'] == 1.0


def test_episodes_side_by_side_play_as_one_after_the_other(tmp_path, capsys):
    """--jobs 2: the episodes in two processes give the outcomes, and the same fingertip paths
    and executed chunks, as one process (every episode draws its noise from its seed)."""
    checkpoint = str(tiny_checkpoint(tmp_path / 'ckpt'))
    results = {jobs: evaluate('spatial', 3, 'checkpoint', seed=100000, checkpoint=checkpoint,
                              progress=False, max_duration_s=1.5, execute_ticks=5,
                              schedule_phase='random', timelines=tmp_path / f'jobs{jobs}',
                              jobs=jobs)
               for jobs in (1, 2)}
    assert results[1]['outcomes'] == results[2]['outcomes']
    assert [o['seed'] for o in results[2]['outcomes']] == [100000, 100001, 100002]
    for seed in (100000, 100001, 100002):
        one, two = (json.loads((tmp_path / f'jobs{j}/spatial_{seed}.json').read_text())
                    for j in (1, 2))
        assert one['plans'] and one['plans'] == two['plans']
        assert one['samples'] == two['samples']
    # Seeds that draw different noise do not give the same paths (the check above can fail).
    first, second = (json.loads((tmp_path / f'jobs2/spatial_{s}.json').read_text())['plans']
                     for s in (100000, 100001))
    assert first != second
    with pytest.raises(ValueError, match='jobs must be >= 1'):
        evaluate('spatial', 1, 'expert', jobs=0, progress=False)
    # Side by side is fast mode's: ros mode runs one graph in real time.
    assert main(['eval', '--policy', 'expert', '--task', 'spatial', '--mode', 'ros', '--jobs',
                 '2']) == 2
    assert '--jobs N >= 1 plays fast-mode episodes side by side' in capsys.readouterr().err
