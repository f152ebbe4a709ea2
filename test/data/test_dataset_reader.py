# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The reader and --check on a v3.0 image dataset written by hand, LeRobot's way, not ours."""
import json

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from remem_vla_ros.data.check import check_dataset
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.data.lerobot import DatasetError

FPS = 30


def png(value):
    ok, buf = cv2.imencode('.png', np.full((8, 8, 3), value, np.uint8))
    return buf.tobytes()


def write_foreign(root, lengths=(3, 4), broken_timestamp=False):
    """Two episodes in two data files, camera 'top', 2-d state, 14 steps per episode file."""
    features = {
        'observation.images.top': {'dtype': 'image', 'shape': [8, 8, 3],
                                   'names': ['height', 'width', 'channels']},
        'observation.state': {'dtype': 'float32', 'shape': [2], 'names': ['x', 'y']},
        'action': {'dtype': 'float32', 'shape': [2], 'names': ['x', 'y']},
        'timestamp': {'dtype': 'float32', 'shape': [1], 'names': None},
        **{k: {'dtype': 'int64', 'shape': [1], 'names': None}
           for k in ('frame_index', 'episode_index', 'index', 'task_index')}}
    episodes, start = [], 0
    for e, n in enumerate(lengths):
        path = root / f'data/chunk-000/file-{e:03d}.parquet'
        path.parent.mkdir(parents=True, exist_ok=True)
        ts = np.arange(n, dtype=np.float32) / FPS + (0.01 if broken_timestamp else 0)
        table = pa.table({
            'observation.images.top': pa.array(
                [{'bytes': png(10 * e + k), 'path': None} for k in range(n)],
                pa.struct([('bytes', pa.binary()), ('path', pa.string())])),
            'observation.state': pa.array([[float(k), float(e)] for k in range(n)],
                                          pa.list_(pa.float32(), 2)),
            'action': pa.array([[float(k + 1), float(e)] for k in range(n)],
                               pa.list_(pa.float32(), 2)),
            'timestamp': pa.array(ts), 'frame_index': pa.array(range(n), pa.int64()),
            'episode_index': pa.array([e] * n, pa.int64()),
            'index': pa.array(range(start, start + n), pa.int64()),
            'task_index': pa.array([0] * n, pa.int64())})
        table = table.replace_schema_metadata({'huggingface': '{}'})
        pq.write_table(table, path, row_group_size=2)
        episodes.append({'episode_index': e, 'tasks': ['stack'], 'length': n,
                         'data/chunk_index': 0, 'data/file_index': e,
                         'dataset_from_index': start, 'dataset_to_index': start + n})
        start += n
    (root / 'meta/episodes/chunk-000').mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist(episodes),
                   root / 'meta/episodes/chunk-000/file-000.parquet')
    pq.write_table(pa.table({'task_index': [0], 'task': ['stack']}), root / 'meta/tasks.parquet')
    stat = {s: [0.0, 0.0] for s in ('min', 'max', 'mean', 'std', 'q01', 'q10', 'q50', 'q90',
                                    'q99')}
    (root / 'meta/stats.json').write_text(json.dumps({
        'observation.state': {**stat, 'count': [start]}, 'action': {**stat, 'count': [start]}}))
    info = {'codebase_version': 'v3.0', 'robot_type': 'koch', 'total_episodes': len(lengths),
            'total_frames': start, 'total_tasks': 1, 'chunks_size': 1000,
            'data_files_size_in_mb': 100, 'video_files_size_in_mb': 200, 'fps': FPS,
            'splits': {'train': f'0:{len(lengths)}'},
            'data_path': 'data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet',
            'video_path': None, 'features': features}
    (root / 'meta/info.json').write_text(json.dumps(info))
    return root


def test_reads_a_foreign_dataset_in_order(tmp_path):
    root = write_foreign(tmp_path / 'ds')
    assert check_dataset(root) == []
    ds = LeRobotDataset(root)
    assert ds.camera_names == ('top',) and ds.num_episodes == 2 and ds.fps == 30
    frames = list(ds.frames(1))
    assert [f.frame_index for f in frames] == [0, 1, 2, 3]
    assert [int(f.images['top'][0, 0, 0]) for f in frames] == [10, 11, 12, 13]
    np.testing.assert_array_equal(frames[2].state, [2.0, 1.0])
    assert frames[0].task == 'stack' and ds.state_names == ['x', 'y']


def test_check_finds_a_broken_clock(tmp_path):
    root = write_foreign(tmp_path / 'ds', broken_timestamp=True)
    assert any('timestamp != frame_index / fps' in p for p in check_dataset(root))


def test_video_datasets_and_non_datasets_are_refused(tmp_path):
    root = write_foreign(tmp_path / 'ds')
    info = json.loads((root / 'meta/info.json').read_text())
    info['features']['observation.images.top']['dtype'] = 'video'
    (root / 'meta/info.json').write_text(json.dumps(info))
    with pytest.raises(DatasetError, match='video features'):
        LeRobotDataset(root)
    with pytest.raises(DatasetError, match='meta/info.json not found'):
        LeRobotDataset(tmp_path)
