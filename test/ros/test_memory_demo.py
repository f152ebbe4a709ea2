# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla demo (make demo): one episode per task through the real processes, success per
task printed, a plot and an image strip per episode written."""
import json

import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.sim.evaluation import POLICY_HZ
from remem_vla_ros.sim.tasks.balanced import balanced_seeds
from tiny_checkpoint import tiny_checkpoint


def test_the_demo_runs_the_closed_loop_and_writes_plot_and_strips(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['demo', '--checkpoint', str(checkpoint), '--tasks', 'visual', '--episodes', '1',
                 '--execute-ticks', '15', '--out', str(tmp_path / 'demo'), '--no-progress']) == 0
    printed = capsys.readouterr().out
    assert 'visual: 0% success over 1 episode(s) (chance 33%); no coloured block touched' \
        in printed
    result = json.loads((tmp_path / 'demo/demo.json').read_text())['visual']
    assert result['mode'] == 'ros'
    # policy_node ticked all along: at least 2 chunks a second (10 is the target; a loaded 2-core
    # CI machine was seen at 4), never more than 10 (DDS may add one at the edges).
    outcome = result['outcomes'][0]
    assert 2.0 * outcome['duration_s'] <= outcome['policy_chunks'] \
        <= POLICY_HZ * outcome['duration_s'] + 2
    assert (tmp_path / 'demo/demo.png').stat().st_size > 0
    assert (tmp_path / 'demo/strips/visual_200000.png').stat().st_size > 0
    timeline = json.loads((tmp_path / 'demo/timelines/visual_200000.json').read_text())
    assert timeline['title'] == 'visual seed 200000 (ros): no coloured block touched'
    assert timeline['samples'][-1]['time_s'] >= outcome['duration_s'] - 0.1
    assert (tmp_path / 'demo/timelines/visual_200000.png').stat().st_size > 0
    # Where each executed chunk was heading, from policy_node's ~/executed_chunk: about one
    # every 15 ticks (1.5 s at 10 Hz; this random checkpoint's chunks were once seen 0.4 s
    # apart, as after a chunk the controller held on), not every tick's chunk (over 100).
    starts = [p['time_s'] for p in timeline['plans']]
    assert 3 <= len(starts) <= outcome['duration_s'] / 1.5 + 2
    assert starts == sorted(starts) and all(len(p['end_tip']) == 3 for p in timeline['plans'])


def test_a_missing_checkpoint_is_a_clear_error(tmp_path, capsys):
    assert main(['demo', '--checkpoint', str(tmp_path / 'nothing'), '--out',
                 str(tmp_path / 'demo')]) == 2
    assert 'no checkpoint at' in capsys.readouterr().err


def test_the_demo_hands_execute_and_ddim_steps_to_policy_node_and_its_seeds_to_the_episodes(
        tmp_path, monkeypatch):
    """policy_node still publishes a chunk every tick (memory sees every frame), so the
    closed loop above cannot tell: the graph's policy_node parameters are checked here."""
    from remem_vla_ros.experiments import memory_demo
    from remem_vla_ros.ros import graph_evaluation, sim_graph

    started, seeds, options = [], [], []

    class Graph:
        def __init__(self, task, log_dir=None, checkpoint=None, policy_parameters=None):
            started.append(policy_parameters)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

    def evaluate(task, *args, **kwargs):
        seeds.append(kwargs['seeds'])
        options.append(kwargs['options'])
        return {'success_rate': 1.0, 'chance': 0.33, 'outcomes': []}

    monkeypatch.setattr(sim_graph, 'SimGraph', Graph)
    monkeypatch.setattr(graph_evaluation, 'evaluate_ros', evaluate)
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    memory_demo.run_demo(str(checkpoint), ['spatial'], tmp_path / 'a', episodes=3,
                         execute_ticks=15)
    memory_demo.run_demo(str(checkpoint), ['spatial'], tmp_path / 'b')
    for extra in ([], ['--ddim-steps', '7', '--no-stamp-trajectories']):
        assert main(['demo', '--checkpoint', str(checkpoint), '--episodes', '1', *extra,
                     '--out', str(tmp_path / 'c'), '--no-progress']) == 0
    ticks = memory_demo.DEFAULT_EXECUTE_TICKS
    stamped = {'smoothing.stamp_trajectories': memory_demo.DEFAULT_STAMP_TRAJECTORIES}
    assert started == [{'execute_ticks': 15}, {},
                       {'execute_ticks': ticks, 'ddim_steps': memory_demo.DEFAULT_DDIM_STEPS,
                        **stamped},
                       {'execute_ticks': ticks, 'ddim_steps': 7,
                        'smoothing.stamp_trajectories': False}]
    assert seeds == [balanced_seeds('spatial', 3, memory_demo.DEMO_SEED)] + \
        [[memory_demo.DEMO_SEED]] * 3
    assert options == [None] * 4
    # A task option reaches the task's episodes and the seeds balanced under it.
    fixed = {'order': 'red,green,yellow'}
    seeds.clear()
    options.clear()
    assert main(['demo', '--checkpoint', str(checkpoint), '--tasks', 'spatial', 'visual',
                 '--episodes', '3', '--task-option', 'visual:order=red,green,yellow',
                 '--out', str(tmp_path / 'd'), '--no-progress']) == 0
    assert options == [None, fixed]
    assert seeds[1] == balanced_seeds('visual', 3, memory_demo.DEMO_SEED, options=fixed)
    assert json.loads((tmp_path / 'd' / 'demo.json').read_text())['visual']['options'] == fixed


def test_seeds_that_do_not_match_the_episodes_are_refused_before_anything_starts():
    from remem_vla_ros.ros.graph_evaluation import evaluate_ros
    with pytest.raises(ValueError, match='2 seeds for 3 episodes'):
        evaluate_ros('spatial', 3, 'expert', seeds=[1, 2])


def test_execute_ticks_below_one_is_refused_before_anything_starts(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['demo', '--checkpoint', str(checkpoint), '--execute-ticks', '0', '--out',
                 str(tmp_path / 'demo')]) == 2
    assert '--execute-ticks must be >= 1, got 0' in capsys.readouterr().err
    assert not (tmp_path / 'demo').exists()


@pytest.mark.parametrize('steps,bound', [('0', '[1, 100]'), ('101', '[1, 100]')])
def test_ddim_steps_outside_the_checkpoints_timesteps_are_refused_before_anything_starts(
        tmp_path, capsys, steps, bound):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['demo', '--checkpoint', str(checkpoint), '--ddim-steps', steps, '--out',
                 str(tmp_path / 'demo')]) == 2
    assert f'--ddim-steps must be in {bound} (the checkpoint\'s DDPM timesteps), got {steps}' \
        in capsys.readouterr().err
    assert not (tmp_path / 'demo').exists()


@pytest.mark.parametrize('option, message', [
    ('spatial:start_pad=left', "is not TASK:KEY=VALUE with TASK one of --tasks (visual)"),
    ('visual:order=red,red,green', 'order'),
    ('visual:colour=red', 'colour')])
def test_a_bad_task_option_is_refused_before_anything_starts(tmp_path, capsys, option,
                                                              message):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['demo', '--checkpoint', str(checkpoint), '--tasks', 'visual', '--task-option',
                 option, '--out', str(tmp_path / 'demo')]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'demo').exists()
