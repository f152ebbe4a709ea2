# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla open-loop: a policy's chunks against its demos, the demo driving."""
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.experiments.open_loop import open_loop
from tiny_checkpoint import tiny_checkpoint


@pytest.fixture(scope='module')
def demo_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp('open_loop')
    assert main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--mode', 'fast',
                 '--out', str(root / 'bags'), '--no-progress']) == 0
    convert([root / 'bags'], root / 'ds', load_profile(), progress=False)
    return root / 'ds'


class _Replay:
    """A 'policy' whose chunk at tick n is the demo's actions n .. n + K - 1 (clipped at the
    end), plus a fixed offset: exactly what open-loop compares against."""

    def __init__(self, actions: np.ndarray, offset: np.ndarray, chunk: int = 30) -> None:
        self.actions, self.offset, self.chunk = actions, offset, chunk

    def reset(self, instruction=None, noise_seed=None) -> None:
        self.tick = 0

    def infer(self, images, state=None):
        rows = np.minimum(np.arange(self.tick, self.tick + self.chunk), len(self.actions) - 1)
        self.tick += 1
        return SimpleNamespace(chunk=self.actions[rows] + self.offset)


def test_the_demo_itself_scores_zero_and_a_known_offset_its_distance(demo_dataset):
    dataset = LeRobotDataset(demo_dataset)
    actions = dataset.read_state_action(0)[1].astype(float)
    exact, ticks = open_loop(_Replay(actions, np.zeros(7)), dataset, [0], rows=(0, 9),
                             progress=False)
    for row in ('0', '9'):
        assert exact['rows'][row]['tip_error_cm_max'] == 0.0
        assert exact['rows'][row]['gripper_agreement'] == 1.0
    assert exact['rows']['9']['ticks'] == len(actions) - 9 == len(ticks['0']['9'])
    assert max(ticks['0']['0']) == 0.0
    # Base joint +0.1 rad rotates the tip about the vertical axis: it moves 2 r sin(0.05),
    # r the tip's horizontal distance from the axis; the gripper row flipped never agrees.
    offset = np.array([0.1, 0, 0, 0, 0, 0, 0.0])
    flipped = actions.copy()
    flipped[:, 6] = 1 - flipped[:, 6]
    turned, _ = open_loop(_Replay(flipped, offset), dataset, [0], rows=(0,), progress=False)
    from remem_vla_ros.experiments.open_loop import fingertips
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    radius = np.linalg.norm(fingertips(UR5Kinematics(), actions[:, :6])[:, :2], axis=1)
    expected_cm = 100 * 2 * radius * math.sin(0.05)
    assert turned['rows']['0']['tip_error_cm_mean'] == pytest.approx(expected_cm.mean(),
                                                                     abs=0.01)
    assert turned['rows']['0']['gripper_agreement'] == 0.0
    # A tick window summarises those ticks alone; hit_share counts the ticks within the radius
    # (1 mm beyond every error of the window: all; 1 mm short of every one: none).
    in_window = expected_cm[5:10]
    for radius_cm, share in ((in_window.max() + 0.1, 1.0), (in_window.min() - 0.1, 0.0)):
        window, _ = open_loop(_Replay(flipped, offset), dataset, [0], rows=(0,),
                              progress=False, ticks=(5, 9), hit_radius_m=radius_cm / 100)
        assert window['rows']['0']['ticks'] == 5 == window['per_episode']['0']['0']['ticks']
        assert window['rows']['0']['tip_error_cm_mean'] == pytest.approx(in_window.mean(),
                                                                         abs=0.01)
        assert window['rows']['0']['hit_share'] == share
    assert exact['rows']['0']['hit_share'] == 1.0


def test_the_cli_reports_a_checkpoint_and_writes_the_report_and_plot(demo_dataset, tmp_path,
                                                                      capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    out = tmp_path / 'report.json'
    assert main(['open-loop', '--checkpoint', str(checkpoint), '--dataset', str(demo_dataset),
                 '--episodes', '0', '--rows', '0', '29', '--ticks', '2', '6',
                 '--ddim-steps', '3', '--json', str(out), '--no-progress']) == 0
    rows = json.loads(capsys.readouterr().out)
    assert set(rows) == {'0', '29'} and rows['0']['tip_error_cm_mean'] > 0
    report = json.loads(out.read_text())
    assert report['per_episode']['0']['29']['ticks'] == rows['29']['ticks']
    assert 0 <= rows['29']['hit_share'] <= 1 and report['hit_radius_cm'] == 3.0
    assert rows['0']['ticks'] == 5 and report['ticks'] == [2, 6]
    assert report['ddim_steps'] == 3
    assert out.with_suffix('.png').stat().st_size > 0


def test_the_curve_reports_every_intermediate_checkpoint_of_a_run_by_step(demo_dataset,
                                                                          tmp_path, capsys):
    """--curve: one report per checkpoints/step-* with weights (a step's directory without
    them, as an interrupted save leaves it, is not one), in step order, and the plot."""
    run = tmp_path / 'run'
    tiny_checkpoint(run / 'checkpoints/step-0000020', spread_rad=0.02)
    tiny_checkpoint(run / 'checkpoints/step-0000010', spread_rad=0.3)
    (run / 'checkpoints/step-0000030').mkdir()
    out = tmp_path / 'curve.json'
    assert main(['open-loop', '--checkpoint', str(run), '--curve', '--dataset',
                 str(demo_dataset), '--episodes', '0', '--rows', '29', '--ticks', '2', '6',
                 '--ddim-steps', '2', '--json', str(out), '--no-progress']) == 0
    printed = json.loads(capsys.readouterr().out)
    assert [p['step'] for p in printed] == [10, 20]
    curve = json.loads(out.read_text())['curve']
    assert [p['checkpoint'] for p in curve] == [str(run / 'checkpoints/step-0000010'),
                                                str(run / 'checkpoints/step-0000020')]
    # Each point is that checkpoint's report: the wider normalisation errs further.
    errors = [p['rows']['29']['tip_error_cm_mean'] for p in curve]
    assert errors[0] > errors[1] > 0 and curve[1]['rows']['29']['ticks'] == 5
    assert out.with_suffix('.png').stat().st_size > 0
    # A directory that is not a training run is a clear error, and nothing is written.
    assert main(['open-loop', '--checkpoint', str(tmp_path / 'nothing'), '--curve',
                 '--dataset', str(demo_dataset), '--json', str(tmp_path / 'x.json'),
                 '--no-progress']) == 1
    assert 'no checkpoints/step-* with weights under' in capsys.readouterr().err
    assert not (tmp_path / 'x.json').exists()


@pytest.mark.parametrize('flags, message', [
    (['--episodes', '5'], 'episode 5 is not in the dataset (it has 1)'),
    (['--rows', '30'], "row 30 is past the checkpoint's chunk of 30"),
    (['--dataset', '/nonexistent'], 'is not a LeRobot dataset'),
    (['--ticks', '10', '5'], 'the tick window must be FIRST LAST with 0 <= FIRST <= LAST'),
    (['--ticks', '100000', '100010'], 'no tick of the episodes lies in the window'),
    (['--hit-radius', '0'], 'the hit radius must be > 0'),
    (['--ddim-steps', '100000'], '--ddim-steps must be in [1, ')])
def test_bad_open_loop_arguments_are_clear_errors(demo_dataset, tmp_path, capsys, flags,
                                                  message):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    out = tmp_path / 'report.json'
    args = ['open-loop', '--checkpoint', str(checkpoint), '--dataset', str(demo_dataset),
            '--episodes', '0', '--json', str(out), '--no-progress']
    assert main([*args, *flags]) == 1
    assert message in capsys.readouterr().err
    assert not out.exists()
