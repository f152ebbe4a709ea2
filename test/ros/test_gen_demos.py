# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""gen-demos end to end: the expert solves the task through the real nodes, the bag converts
with bag2dataset's default profile, and the frame count matches the episode's length. A bag
with a stale stretch (a stall of the machine during the real-time recording) is recorded again.
"""
import json

import pytest

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.bag.synthetic import Recording, write_recording
from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.ros import demo_recorder


def test_recording_problems_names_a_stale_stretch(tmp_path):
    whole = write_recording(tmp_path / 'whole', Recording(duration_s=3.0))
    assert demo_recorder.recording_problems(whole) == []
    gap = write_recording(tmp_path / 'gap', Recording(duration_s=3.0, drop=(1.0, 1.5)))
    problems = demo_recorder.recording_problems(gap)
    assert len(problems) == 1 and problems[0].startswith('stale at [(')


def test_help_gives_the_number_of_recordings(capsys):
    with pytest.raises(SystemExit):
        main(['gen-demos', '--help'])
    help_text = ' '.join(capsys.readouterr().out.split())
    assert f'up to {demo_recorder.RECORD_ATTEMPTS} times' in help_text


def test_a_bag_left_stale_fails_the_run_and_says_which(tmp_path, capsys, monkeypatch):
    def still_stale(task, episodes, out, *args, **kwargs):
        return [{'bag': str(out / 'episode_0000'), 'success': True, 'attempts': 3,
                 'recording_problems': ['stale at [(1.0, 2.0)] s']}]

    monkeypatch.setattr(demo_recorder, 'generate', still_stale)
    assert main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--out',
                 str(tmp_path / 'bags'), '--no-progress']) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out.strip().splitlines()[-1])['stale_bags'] == 1
    assert 'episode_0000 still has stale streams' in captured.err


def test_one_demo_records_succeeds_and_converts(tmp_path, capsys, monkeypatch):
    # The first recording is judged stale (as a stall would leave it): it must be recorded
    # again, and the bag kept is the second one, whole.
    judged = []

    def stale_first(bag):
        judged.append(bag)
        return ['stale at [(1.0, 2.0)] s'] if len(judged) == 1 else real(bag)

    real = demo_recorder.recording_problems
    monkeypatch.setattr(demo_recorder, 'recording_problems', stale_first)
    assert main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--out',
                 str(tmp_path / 'bags'), '--task-option', 'start_pad=right',
                 '--no-progress']) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary['expert_success'] == 1 and summary['stale_bags'] == 0
    result = json.loads((tmp_path / 'bags/gen_demos.json').read_text())[0]
    # At least 2 attempts: the faked stale one was recorded again. A real stall of this
    # machine (CI saw one) can cost one more, and every attempt is judged.
    assert result['attempts'] >= 2 and result['recording_problems'] == []
    assert len(judged) == result['attempts']
    assert 25 * result['duration_s'] < result['camera_frames'] < 32 * result['duration_s']
    convert([tmp_path / 'bags'], tmp_path / 'ds', load_profile(), progress=False)
    ds = LeRobotDataset(tmp_path / 'ds')
    assert ds.num_episodes == 1 and ds.task(0) == 'put the block back where it was'
    # About 10 frames per second of recording (the grid starts once every stream has data).
    assert abs(ds.num_frames - 10 * result['duration_s']) <= 5
    states = [f.state for f in ds.frames(0, decode=False)]
    assert max(s[6] for s in states) == 1.0 and states[0][6] == 0.0   # the gripper closed
