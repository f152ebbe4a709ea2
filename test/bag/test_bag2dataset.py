# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""bag2dataset end to end on bags written with rosbags at realistic rates.

Expected values are computed here from the bag's own stamps (read with rosbags directly) and
the recording's known joint trajectories, not from the converter's code.
"""
import json
import math
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from rosbags.rosbag2 import Reader

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.bag.reading import BagError, header_stamp_ns
from remem_vla_ros.bag.synthetic import (ARM_JOINTS, TYPESTORE, Recording, gripper_position,
                                         joint_positions, write_recording)
from remem_vla_ros.cli.bag2dataset import main as bag2dataset
from remem_vla_ros.data.check import check_dataset
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.data.lerobot import DatasetError

FPS = 10.0
SMALL = dict(duration_s=3.0, width=96, height=80)


def profile(**overrides):
    return load_profile(overrides={'image_size': 64, **overrides})


def stamps_by_topic(path):
    out = {}
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(header_stamp_ns(raw))
    return out


def expected_grid(path, topics):
    stamps = stamps_by_topic(path)
    t0 = max(stamps[t][0] for t in topics)
    t1 = min(stamps[t][-1] for t in topics)
    count = math.floor((t1 - t0) / 1e9 * FPS + 1e-9) + 1
    return t0, count


TOPICS = ('/wrist_camera/color/image_raw', '/third_person_camera/color/image_raw',
          '/joint_states')


@pytest.mark.parametrize('storage,compressed,joint_hz', [('mcap', False, 125.0),
                                                          ('sqlite3', True, 500.0)])
def test_clean_bags_convert_exactly(tmp_path, storage, compressed, joint_hz):
    rec = Recording(storage=storage, compressed=compressed, joint_states_hz=joint_hz, **SMALL)
    bag = write_recording(tmp_path / 'bag', rec)
    summary = convert([bag], tmp_path / 'ds', profile(), progress=False)
    t0, grid_points = expected_grid(bag, TOPICS)
    assert summary.frames == grid_points - 1 and summary.episodes == 1
    assert check_dataset(tmp_path / 'ds') == []
    ds = LeRobotDataset(tmp_path / 'ds')
    frames = list(ds.frames(0))
    assert len(frames) == grid_points - 1 == ds.num_frames
    start = rec.start_ns
    for k, frame in enumerate(frames):
        grid_ns = t0 + round(k * 1e9 / FPS)
        # Latest joint state at or before the grid time: stamps are exactly i / joint_hz.
        t_joint = math.floor((grid_ns - start) / 1e9 * joint_hz + 1e-6) / joint_hz
        np.testing.assert_allclose(frame.state[:6], joint_positions(t_joint), atol=1e-6)
        assert frame.state[6] == (1.0 if gripper_position(t_joint, rec) > 0.45 else 0.0) or \
            abs(gripper_position(t_joint, rec) - 0.4) < 0.06    # inside the hysteresis band
        assert frame.frame_index == k and frame.timestamp == pytest.approx(k / FPS, abs=1e-6)
        assert frame.images['wrist'].shape == (64, 64, 3)
    for a, b in zip(frames, frames[1:]):
        np.testing.assert_array_equal(a.action, b.state)     # action at t = state at t + 1
    # The cameras are not swapped: the synthetic wrist frames have red 60, third_person 160.
    assert abs(float(frames[0].images['wrist'][..., 0].mean()) - 60) < 8
    assert abs(float(frames[0].images['third_person'][..., 0].mean()) - 160) < 8
    assert {f.task for f in frames} == {'put the block back'}


def test_stats_are_the_frames_stats(tmp_path):
    bags = [write_recording(tmp_path / f'b{i}', Recording(seed=i, duration_s=2.0 + i,
                                                          width=96, height=80))
            for i in range(2)]
    convert(bags, tmp_path / 'ds', profile(), progress=False, workers=2)
    ds = LeRobotDataset(tmp_path / 'ds')
    states = np.concatenate([[f.state for f in ds.frames(e, decode=False)]
                             for e in range(ds.num_episodes)])
    stats = ds.stats['observation.state']
    np.testing.assert_allclose(stats['mean'], states.mean(0), atol=1e-5)
    np.testing.assert_allclose(stats['std'], states.std(0), atol=1e-5)
    np.testing.assert_allclose(stats['min'], states.min(0), atol=1e-6)
    assert stats['count'] == [len(states)]
    image = ds.stats['observation.images.wrist']
    assert np.asarray(image['mean']).shape == (3, 1, 1)
    assert 0 <= np.asarray(image['min']).min() and np.asarray(image['max']).max() <= 1


def test_files_follow_the_v3_layout(tmp_path):
    bag = write_recording(tmp_path / 'bag', Recording(**SMALL))
    convert([bag], tmp_path / 'ds', profile(), progress=False)
    root = tmp_path / 'ds'
    info = json.loads((root / 'meta/info.json').read_text())
    assert info['codebase_version'] == 'v3.0' and info['fps'] == FPS
    assert info['data_path'] == 'data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet'
    assert info['video_path'] is None and info['splits'] == {'train': '0:1'}
    assert info['features']['observation.images.wrist'] == {
        'dtype': 'image', 'shape': [64, 64, 3], 'names': ['height', 'width', 'channels']}
    assert info['features']['observation.state']['names'] == [*ARM_JOINTS, 'gripper']
    assert info['features']['index'] == {'dtype': 'int64', 'shape': [1], 'names': None}
    data = pq.read_table(root / 'data/chunk-000/file-000.parquet')
    state_type = data.schema.field('observation.state').type
    assert pa.types.is_fixed_size_list(state_type) and state_type.list_size == 7
    assert state_type.value_type == pa.float32()
    assert data.schema.field('observation.images.wrist').type.names == ['bytes', 'path']
    hf = json.loads(data.schema.metadata[b'huggingface'])['info']['features']
    assert hf['observation.images.wrist'] == {'_type': 'Image'}
    episodes = pq.read_table(root / 'meta/episodes/chunk-000/file-000.parquet').to_pylist()
    assert episodes[0]['dataset_from_index'] == 0 and episodes[0]['tasks'] == [
        'put the block back']
    assert 'stats/action/q99' in episodes[0]
    tasks = pq.read_table(root / 'meta/tasks.parquet').to_pylist()
    assert tasks == [{'task_index': 0, 'task': 'put the block back'}]
    ours = json.loads((root / 'meta/remem_vla_ros.json').read_text())
    assert ours['camera_names'] == ['wrist', 'third_person'] and len(
        ours['sources'][0]['sha256']) == 64
    # Real capture times travel along; the frame clock is frame_index / fps.
    assert data['capture_time.wrist'][0].as_py() > 1.7e9


def test_a_dropped_camera_stretch_is_cut_and_reported(tmp_path):
    rec = Recording(duration_s=5.0, width=96, height=80, drop=(1.0, 1.5))
    bag = write_recording(tmp_path / 'bag', rec)
    summary = convert([bag], tmp_path / 'ds', profile(), progress=False)
    report = summary.reports[0]
    assert report.stale and report.cut is not None
    a, b = report.cut
    assert summary.frames == b - a - 1
    # The kept stretch is after the gap, the longer side; nothing stale is inside it.
    assert report.stale[0][0] > 1.0 and a > 10
    with pytest.raises(BagError, match='stale'):
        convert([bag], tmp_path / 'fail', profile(on_stale='fail'), progress=False)
    with pytest.raises(BagError, match='no episode could be converted'):
        convert([bag], tmp_path / 'drop', profile(on_stale='drop'), progress=False)
    assert not (tmp_path / 'fail').exists() and not (tmp_path / 'drop').exists()


def test_bare_mcap_file_and_raw_encodings(tmp_path):
    bag = write_recording(tmp_path / 'bag', Recording(encoding='bgr8', **SMALL))
    bare = tmp_path / 'bare.mcap'
    shutil.copy(next(bag.glob('*.mcap')), bare)
    convert([bare], tmp_path / 'ds', profile(), progress=False)
    frame = next(LeRobotDataset(tmp_path / 'ds').frames(0))
    assert abs(float(frame.images['wrist'][..., 0].mean()) - 60) < 8   # bgr8 read as BGR
    mono = write_recording(tmp_path / 'mono', Recording(encoding='mono8', **SMALL))
    convert([mono], tmp_path / 'ds_mono', profile(), progress=False)
    image = next(LeRobotDataset(tmp_path / 'ds_mono').frames(0)).images['wrist']
    assert np.array_equal(image[..., 0], image[..., 1])


def test_png_compressed_images_and_older_metadata(tmp_path):
    bag = write_recording(tmp_path / 'bag', Recording(compressed=True, compressed_format='png',
                                                      bag_version=8, storage='sqlite3',
                                                      **SMALL))
    assert 'version: 8' in (bag / 'metadata.yaml').read_text()
    convert([bag], tmp_path / 'ds', profile(), progress=False)
    frame = next(LeRobotDataset(tmp_path / 'ds').frames(0))
    assert abs(float(frame.images['third_person'][..., 0].mean()) - 160) < 8


def test_episode_markers_split_a_bag(tmp_path):
    bag = write_recording(tmp_path / 'bag', Recording(duration_s=4.0, width=96, height=80,
                                                      markers_s=(0.0, 2.0)))
    summary = convert([bag], tmp_path / 'ds', profile(episode_marker_topic='/episode_marker'),
                      progress=False)
    assert summary.episodes == 2
    ds = LeRobotDataset(tmp_path / 'ds')
    assert [ds.episode_length(e) for e in range(2)] == [19, summary.frames - 19]


def test_instruction_sources_and_gripper_command_topic(tmp_path):
    bag = write_recording(tmp_path / 'bag', Recording(gripper_commands=True, **SMALL))
    (bag / 'instruction.txt').write_text('from the sidecar\n')
    p = profile(gripper={'joint': None, 'command_topic': '/gripper_controller/commands',
                         'threshold': 0.5, 'hysteresis': 0.0})
    convert([bag], tmp_path / 'a', p, progress=False)
    ds = LeRobotDataset(tmp_path / 'a')
    frames = list(ds.frames(0, decode=False))
    assert ds.task(0) == 'from the sidecar'
    closed = [f.state[6] for f in frames]
    assert closed[0] == 0.0 and 1.0 in closed      # closes at 2 s, the recording is 3 s
    convert([bag], tmp_path / 'b', p, instruction='from the CLI', progress=False)
    assert LeRobotDataset(tmp_path / 'b').task(0) == 'from the CLI'


def test_interventions_say_which_frames_the_expert_drove(tmp_path):
    # An HG-DAgger takeover: the policy drives from the start, the expert from 1.5 s on; a
    # plain demo (no topic) beside it is all expert.
    takeover = write_recording(tmp_path / 'a_takeover', Recording(
        interventions_s=((0.0, False), (1.5, True)), **SMALL))
    plain = write_recording(tmp_path / 'b_plain', Recording(seed=2, **SMALL))
    late = write_recording(tmp_path / 'c_late', Recording(seed=3, interventions_s=(
        (0.5, True), (1.0, False), (2.0, True)), **SMALL))
    summary = convert([takeover, plain, late], tmp_path / 'ds', profile(), progress=False)
    ds = LeRobotDataset(tmp_path / 'ds')
    grid = [np.array([f.timestamp for f in ds.frames(e, decode=False)]) for e in range(3)]
    expert = [ds.read_episode(e).expert for e in range(3)]
    # The grid starts at the first joint state (t = 0); a frame is the expert's from the
    # first message at or before its grid point; before the first message, the policy's.
    np.testing.assert_array_equal(expert[0], grid[0] >= 1.5 - 1e-6)
    assert expert[1].all() and expert[1].size == ds.episode_length(1)
    np.testing.assert_array_equal(expert[2], ((grid[2] >= 0.5 - 1e-6) & (grid[2] < 1.0 - 1e-6))
                                  | (grid[2] >= 2.0 - 1e-6))
    assert summary.reports[0].policy_frames == int((~expert[0]).sum()) == 15
    assert 'driven by the policy' in '\n'.join(summary.lines())
    assert check_dataset(tmp_path / 'ds') == []
    # Turned off in the profile, the topic is ignored: all expert.
    convert([takeover], tmp_path / 'off', profile(intervention_topic=None), progress=False)
    assert LeRobotDataset(tmp_path / 'off').read_episode(0).expert.all()


def test_append_adds_episodes_and_keeps_old_files(tmp_path):
    a = write_recording(tmp_path / 'a', Recording(**SMALL))
    b = write_recording(tmp_path / 'b', Recording(seed=3, instruction='press the button',
                                                  **SMALL))
    convert([a], tmp_path / 'ds', profile(), progress=False)
    first_file = tmp_path / 'ds/data/chunk-000/file-000.parquet'
    inode = first_file.stat().st_ino
    convert([b], tmp_path / 'ds', profile(), append=True, progress=False)
    assert check_dataset(tmp_path / 'ds') == []
    ds = LeRobotDataset(tmp_path / 'ds')
    assert ds.num_episodes == 2 and [ds.task(0), ds.task(1)] == ['put the block back',
                                                                'press the button']
    assert first_file.stat().st_ino == inode            # hard link: never rewritten
    assert len(list(ds.frames(1, decode=False))) == ds.episode_length(1)
    with pytest.raises(DatasetError, match='already exists'):
        convert([b], tmp_path / 'ds', profile(), progress=False)
    # A dataset converted before is_expert_action existed: appending names the difference
    # and leaves it as it was.
    info_path = tmp_path / 'ds/meta/info.json'
    info = json.loads(info_path.read_text())
    del info['features']['is_expert_action']
    info_path.write_text(json.dumps(info))
    with pytest.raises(DatasetError, match='features differing: is_expert_action'):
        convert([b], tmp_path / 'ds', profile(), append=True, progress=False)
    assert json.loads(info_path.read_text()) == info
    assert not list(tmp_path.glob('ds.partial-*'))


# -- bad input: one clear error naming bag and topic, nothing half-written ---------------------

def write_bad(tmp_path, kind):
    path = tmp_path / kind
    if kind == 'truncated':
        bag = write_recording(path, Recording(**SMALL))
        file = next(bag.glob('*.mcap'))
        data = file.read_bytes()
        file.write_bytes(data[:len(data) // 2])
        return bag, 'corrupt or truncated|cannot open'
    if kind == 'missing_topic':
        return write_recording(path, Recording(cameras={'wrist': '/wrist_camera/color/'
                                                        'image_raw'}, **SMALL)), \
            'third_person_camera.*not in the bag'
    if kind == 'unsupported_encoding':
        return write_recording(path, Recording(encoding='16UC1', **SMALL)), \
            "topic /wrist_camera.*16UC1.*not supported"
    if kind == 'size_change':
        return write_recording(path, Recording(resize_at_s=1.5, **SMALL)), \
            'image size changed mid-bag'
    if kind == 'non_monotonic':
        return write_recording(path, Recording(stamps_back_at_s=1.0, **SMALL)), \
            'topic /wrist_camera.*non-monotonic'
    if kind == 'joint_mismatch':
        return path, "joints \\['elbow_joint'\\]"
    if kind == 'unknown_type':
        return write_recording(path, Recording(**SMALL)), \
            'topic /instruction \\(camera third_person\\) has type std_msgs/msg/String'
    if kind == 'intervention_type':
        return write_recording(path, Recording(interventions_s=((0.0, False),),
                                               intervention_type='std_msgs/msg/String',
                                               **SMALL)), \
            'topic /intervention has type std_msgs/msg/String, expected std_msgs/msg/Bool'
    if kind == 'empty':
        from rosbags.rosbag2 import Writer
        with Writer(path, version=9) as writer:
            writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                  typestore=TYPESTORE)
        return path, 'not in the bag|no messages'
    raise AssertionError(kind)


BAD = ['truncated', 'missing_topic', 'unsupported_encoding', 'size_change', 'non_monotonic',
       'unknown_type', 'empty', 'joint_mismatch', 'intervention_type']


@pytest.mark.parametrize('kind', BAD)
def test_bad_bags_fail_clearly_and_leave_nothing(tmp_path, kind):
    bag, pattern = write_bad(tmp_path, kind)
    p = profile()
    if kind == 'joint_mismatch':
        bag = write_recording(bag, Recording(**SMALL))
        p = profile(joint_names=['shoulder_pan_joint', 'elbow_joint', 'elbow_joint'.upper()])
        pattern = "joints \\['ELBOW_JOINT'\\]"
    if kind == 'unknown_type':   # a camera mapped onto a topic of another type
        p = profile(cameras={'wrist': {'topic': '/wrist_camera/color/image_raw'},
                             'third_person': {'topic': '/instruction'}})
    with pytest.raises(BagError, match=pattern) as error:
        convert([bag], tmp_path / 'ds', p, progress=False)
    assert str(bag) in str(error.value)
    assert not (tmp_path / 'ds').exists()
    assert not list(tmp_path.glob('ds.partial-*'))


def test_keep_going_converts_the_rest_and_lists_failures(tmp_path, capsys):
    # The bad bag sorts first and fails only while writing frames (pass 2), after the good
    # one was placed behind it: the good episode must be renumbered to index 0.
    good = write_recording(tmp_path / 'z_good', Recording(**SMALL))
    bad, _ = write_bad(tmp_path, 'size_change')
    code = bag2dataset([str(good), str(bad), '--out', str(tmp_path / 'ds'), '--keep-going',
                        '--image-size', '64', '--no-progress'])
    out = capsys.readouterr().out
    assert code == 1 and 'FAILED' in out and 'size_change' in out
    assert LeRobotDataset(tmp_path / 'ds').num_episodes == 1
    assert check_dataset(tmp_path / 'ds') == []
    assert len(list((tmp_path / 'ds/data').rglob('*.parquet'))) == 1   # no orphan file
    code = bag2dataset([str(good), str(bad), '--out', str(tmp_path / 'ds2'), '--no-progress'])
    assert code == 1 and not (tmp_path / 'ds2').exists()
    assert 'image size changed' in capsys.readouterr().err


def test_an_interrupted_run_leaves_nothing_that_looks_like_a_dataset(tmp_path, monkeypatch):
    from remem_vla_ros.data import lerobot
    bag = write_recording(tmp_path / 'bag', Recording(**SMALL))

    def interrupted(self, written):
        raise KeyboardInterrupt

    monkeypatch.setattr(lerobot.DatasetWriter, 'finish', interrupted)
    with pytest.raises(KeyboardInterrupt):
        convert([bag], tmp_path / 'ds', profile(), progress=False)
    assert list(tmp_path.iterdir()) == [tmp_path / 'bag']


def test_cli_check_and_argument_errors(tmp_path, capsys):
    bag = write_recording(tmp_path / 'bag', Recording(**SMALL))
    assert bag2dataset([str(bag), '--out', str(tmp_path / 'ds'), '--camera',
                        'wrist=/wrist_camera/color/image_raw', '--camera',
                        'third_person=/third_person_camera/color/image_raw',
                        '--image-size', '64', '--no-progress']) == 0
    assert bag2dataset(['--check', str(tmp_path / 'ds')]) == 0
    (tmp_path / 'ds/data/chunk-000/file-000.parquet').unlink()
    assert bag2dataset(['--check', str(tmp_path / 'ds')]) == 1
    assert 'is missing' in capsys.readouterr().err
    assert bag2dataset([str(bag), '--out', str(tmp_path / 'x'), '--camera', 'wrist']) == 1
    assert 'NAME=TOPIC' in capsys.readouterr().err
