# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla probe: per stage, how much the three start pads differ (spatial, long_horizon),
or the three cue colours (visual, long_horizon)."""
import json

import numpy as np
import pytest

from fake_dataset import write_dataset

from remem_vla_ros.cli.main import main
from remem_vla_ros.model.config import preset
from remem_vla_ros.training.backbone_pretraining import pretrain
from remem_vla_ros.training.pretrain_config import PretrainConfig
from tiny_checkpoint import tiny_checkpoint


def test_the_probe_reports_every_stage_and_the_expert_separates_the_pads(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--draws', '2']) == 0
    report = json.loads(capsys.readouterr().out)
    stages = report['pad_difference_vs_left']
    assert set(stages) == {'backbone_action_rows', 'backbone_memory_rows',
                           'connector_action_features', 'action_condition'}
    assert all(len(v) == 2 and all(x >= 0 for x in v) for v in stages.values())
    # The seeded random backbone is nearly blind to where the block stands (BENCHMARKS.md).
    assert max(stages['backbone_action_rows']) < 0.01
    chunks = report['joint0_at_chunk_end']
    assert chunks['time_s'] == 2.9
    experts = [chunks[p]['expert'] for p in ('left', 'middle', 'right')]
    assert max(experts) - min(experts) > 0.2          # the expert goes to three places
    assert report['between_pad_range_ratio'] >= 0
    # The stored (JPEG) frame is drawn with the same noise: the gap is the frames' alone.
    gaps = [abs(chunks[p]['policy_mean'] - chunks[p]['policy_mean_stored_frame'])
            for p in ('left', 'middle', 'right')]
    assert report['codec_gap_rad'] == pytest.approx(max(gaps), abs=1e-3)
    # Held on the first frame, a blind backbone's memory is the same whatever the pad; the
    # chunk level has had one update by tick k + 1 = 31.
    memory = report['memory_difference_vs_left']
    assert set(memory) == {'after_6_ticks', 'after_31_ticks'}
    assert max(memory['after_6_ticks']['frame']) < 0.01
    assert max(memory['after_31_ticks']['chunk']) < 0.01


def test_long_horizon_varies_the_pad_alone_and_keeps_the_cue_and_the_order(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'long_horizon', '--draws',
                 '2', '--task-option', 'cue=green', '--task-option',
                 'order=red,green,yellow']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['task'] == 'long_horizon'
    assert report['options'] == {'cue': 'green', 'order': 'red,green,yellow'}
    # Its expert's first 2 s go to READY (on the way to every pad), yet by the first chunk's
    # end (2.9 s) it is on its way to three places (-0.02, -0.23, -0.43 rad).
    chunks = report['joint0_at_chunk_end']
    experts = [chunks[p]['expert'] for p in ('left', 'middle', 'right')]
    assert max(experts) - min(experts) > 0.2
    assert max(report['pad_difference_vs_left']['backbone_action_rows']) < 0.01


@pytest.mark.parametrize('task', ['visual', 'long_horizon'])
def test_varying_the_cue_reports_the_stages_and_memory_per_colour(tmp_path, capsys, task):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', task, '--vary', 'cue',
                 '--task-option', 'order=red,green,yellow']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['varied'] == 'cue' and 'joint0_at_chunk_end' not in report
    stages = report['cue_difference_vs_red']
    assert set(stages) == {'backbone_action_rows', 'backbone_memory_rows',
                           'connector_action_features', 'action_condition'}
    assert all(len(v) == 2 and all(x >= 0 for x in v) for v in stages.values())
    # The frames do differ (the light), so the seeded backbone's rows do, if only a little.
    assert 0 < max(stages['backbone_memory_rows']) < 0.05
    assert set(report['memory_difference_vs_red']) == {'after_6_ticks', 'after_31_ticks'}


def test_varying_the_order_reports_the_stages_and_memory_per_instruction(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'sequential', '--vary',
                 'order']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['varied'] == 'order' and 'joint0_at_chunk_end' not in report
    stages = report['order_difference_vs_red,green,yellow']      # the five other orders
    assert all(len(v) == 5 and min(v) > 0 for v in stages.values())
    assert set(report['memory_difference_vs_red,green,yellow']) == {'after_6_ticks',
                                                                    'after_31_ticks'}
    # The orders differ in the prompt alone: on the same frame the state's rows are equal.
    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    scenes = [Scene(UR5Kinematics(), 'sequential', 100_000, {'order': order})
              for order in ('red,green,yellow', 'yellow,green,red')]
    assert np.array_equal(scenes[0].frames()['third_person'], scenes[1].frames()['third_person'])
    assert scenes[0].episode.instruction != scenes[1].episode.instruction
    # Refused: the order on another task, and an order fixed while it is varied.
    assert main(['probe', '--checkpoint', str(checkpoint), '--vary', 'order']) == 2
    assert 'varying order is for sequential (the instruction)' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'sequential', '--vary',
                 'order', '--task-option', 'order=red,green,yellow']) == 1
    assert 'plays every order' in capsys.readouterr().err
    assert capsys.readouterr().out == ''


def test_the_cue_frames_differ_only_in_the_light():
    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    options = {'start_pad': 'left', 'order': 'red,green,yellow'}
    views = [Scene(UR5Kinematics(), 'long_horizon', 100_000, {**options, 'cue': cue})
             .frames()['third_person'] for cue in ('red', 'green', 'yellow')]
    changed = np.any(views[0] != views[1], axis=-1) | np.any(views[0] != views[2], axis=-1)
    assert 0 < changed.mean() < 0.02        # a few hundred pixels ...
    rows, cols = np.nonzero(changed)        # ... in one small patch: the light
    box = (np.ptp(rows) + 1) * (np.ptp(cols) + 1) / changed.size
    assert box < 0.03


def test_the_cue_probe_refuses_what_it_cannot_vary(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    # spatial has no cue light; the read-out probe has no --vary; a fixed cue is not varied.
    assert main(['probe', '--checkpoint', str(checkpoint), '--vary', 'cue']) == 2
    assert 'varying cue is for visual and long_horizon' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--vary', 'cue', '--task', 'visual',
                 '--decision-tick', '47']) == 2
    assert '--vary is the first-frame probe' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--vary', 'cue', '--task', 'visual',
                 '--task-option', 'cue=red']) == 1
    assert 'plays every cue' in capsys.readouterr().err
    assert capsys.readouterr().out == ''


def test_the_frames_differ_only_where_the_block_stands():
    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    options = {'cue': 'green', 'order': 'red,green,yellow'}
    views = [Scene(UR5Kinematics(), 'long_horizon', 100_000, {**options, 'start_pad': pad})
             .frames()['third_person'] for pad in ('left', 'middle', 'right')]
    changed = np.any(views[0] != views[2], axis=-1)
    assert 0 < changed.mean() < 0.05        # the block, a few percent of the view


def test_a_missing_checkpoint_is_a_clear_error(tmp_path, capsys):
    assert main(['probe', '--checkpoint', str(tmp_path / 'nothing')]) == 1
    assert 'not a checkpoint' in capsys.readouterr().err


def test_a_stored_frame_is_the_jpeg_round_trip_of_the_raw_one():
    from remem_vla_ros.experiments.pad_probe import as_stored
    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    raw = Scene(UR5Kinematics(), 'spatial', 0, {'start_pad': 'middle'}).frames()['wrist']
    stored = as_stored(raw)
    assert stored.shape == raw.shape and stored.dtype == np.uint8
    difference = np.abs(stored.astype(int) - raw.astype(int))
    assert 0 < difference.mean() < 2 and difference.max() > 2   # small, but not nothing


@pytest.fixture(scope='module')
def backbone_dir(tmp_path_factory):
    """A pretrain-backbone directory: a few steps, enough to move the weights off the seeded
    init."""
    root = tmp_path_factory.mktemp('backbone')
    dataset = write_dataset(root / 'ds', lengths=(5, 4), size=32)
    pretrain(dataset, root / 'pre', preset('tiny'),
             PretrainConfig(steps=20, batch_size=2, lr=3e-3, frames=8, readouts=4,
                            decoded_readouts=2))
    return root / 'pre'


CUE_ARGS = ['--task', 'long_horizon', '--vary', 'cue', '--task-option', 'order=red,green,yellow']


def test_a_pretrained_backbone_is_probed_as_a_fresh_policy_on_it_reads_it(backbone_dir,
                                                                           tmp_path, capsys):
    assert main(['probe', '--backbone', str(backbone_dir), *CUE_ARGS]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['backbone_dir'] == str(backbone_dir) and report['varied'] == 'cue'
    rows = report['cue_difference_vs_red']
    assert set(rows) == {'backbone_action_rows', 'backbone_memory_rows'}      # no policy yet
    assert all(len(v) == 2 and min(v) > 0 for v in rows.values())
    # The rows of an untrained policy checkpoint on that backbone (the same seed-0 queries),
    # and not those of one on the seeded init: the probe reads the pretrained weights.
    on_it = tiny_checkpoint(tmp_path / 'on', **{'backbone.pretrained': str(backbone_dir)})
    assert main(['probe', '--checkpoint', str(on_it), *CUE_ARGS]) == 0
    trained_on = json.loads(capsys.readouterr().out)['cue_difference_vs_red']
    assert {k: trained_on[k] for k in rows} == rows
    assert main(['probe', '--checkpoint', str(tiny_checkpoint(tmp_path / 'seeded')),
                 *CUE_ARGS]) == 0
    seeded = json.loads(capsys.readouterr().out)['cue_difference_vs_red']
    assert seeded['backbone_memory_rows'] != rows['backbone_memory_rows']
    # The start pads too, on spatial (the default).
    assert main(['probe', '--backbone', str(backbone_dir)]) == 0
    pads = json.loads(capsys.readouterr().out)
    assert set(pads['pad_difference_vs_left']) == set(rows) and pads['task'] == 'spatial'
    # And the instructed orders, on sequential.
    assert main(['probe', '--backbone', str(backbone_dir), '--task', 'sequential', '--vary',
                 'order']) == 0
    orders = json.loads(capsys.readouterr().out)['order_difference_vs_red,green,yellow']
    assert set(orders) == set(rows) and all(len(v) == 5 for v in orders.values())


def test_the_backbone_probe_refuses_what_it_cannot_read(backbone_dir, tmp_path, capsys):
    # A directory that pretrain-backbone did not write, e.g. a policy checkpoint.
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--backbone', str(checkpoint)]) == 1
    assert 'not a remem-vla pretrain-backbone directory' in capsys.readouterr().err
    # The read-out probe needs a policy; a cue on spatial is refused as with --checkpoint.
    assert main(['probe', '--backbone', str(backbone_dir), '--decision-tick', '135']) == 2
    assert 'needs a policy --checkpoint' in capsys.readouterr().err
    assert main(['probe', '--backbone', str(backbone_dir), '--vary', 'cue']) == 2
    assert 'varying cue is for visual and long_horizon' in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(['probe', '--backbone', str(backbone_dir), '--checkpoint', str(checkpoint)])
    assert exit_.value.code == 2
    assert 'not allowed with argument' in capsys.readouterr().err
    assert capsys.readouterr().out == ''


def test_the_cli_offers_what_the_probe_varies():
    """--vary's and --task's choices are spelled out in the parser (building it must not
    import the simulator); they must stay the probe's VARIED keys, and the tasks the two probes
    take (the first-frame probe's per varied quantity, the read-out probe's PROBED)."""
    from remem_vla_ros.cli.main import build_parser
    from remem_vla_ros.experiments.pad_probe import VARIED
    from remem_vla_ros.experiments.readout_probe import PROBED
    probe_parser = build_parser()._subparsers._group_actions[0].choices['probe']
    vary, task = (next(a for a in probe_parser._actions if a.dest == dest)
                  for dest in ('vary', 'task'))
    assert tuple(vary.choices) == tuple(VARIED)
    probed = {t for _, tasks in VARIED.values() for t in tasks} | set(PROBED)
    assert set(task.choices) == probed and len(task.choices) == len(probed)
