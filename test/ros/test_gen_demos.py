# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""gen-demos end to end: the expert solves the task through the real nodes, the bag converts
with bag2dataset's default profile, and the frame count matches the episode's length."""
import json

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset


def test_one_demo_records_succeeds_and_converts(tmp_path, capsys):
    assert main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--out',
                 str(tmp_path / 'bags'), '--task-option', 'start_pad=right',
                 '--no-progress']) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary['expert_success'] == 1
    result = json.loads((tmp_path / 'bags/gen_demos.json').read_text())[0]
    assert 25 * result['duration_s'] < result['camera_frames'] < 32 * result['duration_s']
    convert([tmp_path / 'bags'], tmp_path / 'ds', load_profile(), progress=False)
    ds = LeRobotDataset(tmp_path / 'ds')
    assert ds.num_episodes == 1 and ds.task(0) == 'put the block back where it was'
    # About 10 frames per second of recording (the grid starts once every stream has data).
    assert abs(ds.num_frames - 10 * result['duration_s']) <= 5
    states = [f.state for f in ds.frames(0, decode=False)]
    assert max(s[6] for s in states) == 1.0 and states[0][6] == 0.0   # the gripper closed
