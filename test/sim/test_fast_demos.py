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
