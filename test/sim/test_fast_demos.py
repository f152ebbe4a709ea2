# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""gen-demos --mode fast: the same bag on the simulated clock, converted by bag2dataset's
default profile, with the frame count the episode's length gives."""
import json

from rosbags.highlevel import AnyReader

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset


def test_a_fast_demo_has_real_rates_succeeds_and_converts(tmp_path, capsys):
    assert main(['gen-demos', '--task', 'temporal', '--episodes', '2', '--mode', 'fast',
                 '--out', str(tmp_path / 'bags'), '--task-option', 'hold_s=2',
                 '--no-progress']) == 0
    results = json.loads((tmp_path / 'bags/gen_demos.json').read_text())
    assert [r['success'] for r in results] == [True, True]
    duration = results[0]['duration_s']
    with AnyReader([tmp_path / 'bags/episode_0000']) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
    assert abs(counts['/joint_states'] - 125 * duration) <= 2
    assert abs(counts['/wrist_camera/color/image_raw'] - 30 * duration) <= 2
    assert types['/third_person_camera/color/image_raw'] == 'sensor_msgs/msg/CompressedImage'
    convert([tmp_path / 'bags'], tmp_path / 'ds', load_profile(), progress=False)
    ds = LeRobotDataset(tmp_path / 'ds')
    assert ds.num_episodes == 2 and ds.task(0).startswith('press and hold the button for 2')
    # 10 frames a second of recording (the grid starts once every stream has data).
    assert all(abs(ds.episode_length(e) - 10 * duration) <= 2 for e in range(2))


def test_png_demos_give_the_frames_evaluation_renders_bit_for_bit(tmp_path, capsys):
    """--image-format png, converted with bag2dataset's PNG storage: the dataset's first frame
    is the scene's render itself; the default JPEG path is not (its artefacts are what a
    policy fitted in BENCHMARKS.md's tenth attempt)."""
    import dataclasses

    import numpy as np

    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

    rendered = Scene(UR5Kinematics(), 'temporal', 0, {'hold_s': 2}).frames()
    first = {}
    for image_format in ('png', 'jpeg'):
        bags = tmp_path / f'bags-{image_format}'
        assert main(['gen-demos', '--task', 'temporal', '--episodes', '1', '--mode', 'fast',
                     '--out', str(bags), '--task-option', 'hold_s=2', '--image-format',
                     image_format, '--no-progress']) == 0
        with AnyReader([bags / 'episode_0000']) as reader:
            connection = next(c for c in reader.connections
                              if c.topic == '/wrist_camera/color/image_raw')
            _, _, raw = next(reader.messages(connections=[connection]))
            assert reader.deserialize(raw, connection.msgtype).format == image_format
        profile = dataclasses.replace(load_profile(), image_format=image_format)
        convert([bags], tmp_path / f'ds-{image_format}', profile, progress=False)
        frame = next(LeRobotDataset(tmp_path / f'ds-{image_format}').frames(0))
        first[image_format] = frame.images
    for camera in ('wrist', 'third_person'):
        assert np.array_equal(first['png'][camera], rendered[camera])
        assert not np.array_equal(first['jpeg'][camera], rendered[camera])


def test_png_is_refused_where_the_recording_is_raw(tmp_path, capsys):
    assert main(['gen-demos', '--task', 'temporal', '--episodes', '1', '--mode', 'ros',
                 '--out', str(tmp_path / 'bags'), '--image-format', 'png']) == 2
    assert '--image-format is for --mode fast' in capsys.readouterr().err
    assert not (tmp_path / 'bags').exists()


def test_balanced_demos_start_once_on_every_pad(tmp_path, capsys):
    from remem_vla_ros.sim.tasks import make_episode
    from remem_vla_ros.sim.tasks.balanced import balanced_seeds

    assert main(['gen-demos', '--task', 'spatial', '--episodes', '3', '--mode', 'fast',
                 '--balanced', '--out', str(tmp_path / 'bags'), '--no-progress']) == 0
    results = json.loads((tmp_path / 'bags/gen_demos.json').read_text())
    seeds = [r['seed'] for r in results]
    assert seeds == balanced_seeds('spatial', 3) and seeds != [0, 1, 2]
    pads = [make_episode('spatial', s).info['start_pad'] for s in seeds]
    assert sorted(pads) == ['left', 'middle', 'right']
    assert all(r['success'] for r in results)
    assert sorted(p.name for p in (tmp_path / 'bags').glob('episode_*')) == [
        'episode_0000', 'episode_0001', 'episode_0002']


def test_balanced_with_an_option_that_fixes_the_answer_or_no_episodes_is_refused(tmp_path,
                                                                                 capsys):
    common = ['gen-demos', '--task', 'spatial', '--mode', 'fast', '--out', str(tmp_path / 'b')]
    assert main(common + ['--episodes', '3', '--balanced',
                          '--task-option', 'start_pad=left']) == 2
    assert ("--balanced: the options {'start_pad': 'left'} give every spatial episode the "
            "answer return_pad=left: there are no answers to balance"
            in capsys.readouterr().err)
    assert main(common + ['--episodes', '0']) == 2
    assert '--episodes must be >= 1, got 0' in capsys.readouterr().err
    assert not (tmp_path / 'b').exists()
