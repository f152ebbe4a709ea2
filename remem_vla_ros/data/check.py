# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Validate a LeRobot v3.0 image dataset against the layout in REFERENCE.md (``--check``).

Reads every data file's index columns (not the images, except the first and last frame of each
episode, which must decode to the declared shape). Returns the problems found; none = valid.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from remem_vla_ros.data.image_codec import ImageCodecError, decode_bytes
from remem_vla_ros.data.lerobot import (DATA_PATH, EPISODES_PATH, DatasetError, arrow_type,
                                        read_info)
from remem_vla_ros.data.stats import STAT_NAMES

INFO_KEYS = ('codebase_version', 'robot_type', 'total_episodes', 'total_frames', 'total_tasks',
             'chunks_size', 'data_files_size_in_mb', 'video_files_size_in_mb', 'fps', 'splits',
             'data_path', 'video_path', 'features')
EPISODE_COLUMNS = ('episode_index', 'tasks', 'length', 'data/chunk_index', 'data/file_index',
                   'dataset_from_index', 'dataset_to_index')
INDEX_COLUMNS = ('index', 'episode_index', 'frame_index', 'timestamp', 'task_index')


def check_dataset(root: str | Path) -> list[str]:
    root = Path(root)
    try:
        info = read_info(root)
    except DatasetError as error:
        return [str(error)]
    problems = [f'info.json: missing {k!r}' for k in INFO_KEYS if k not in info]
    features = info.get('features', {})
    for key, spec in features.items():
        if '/' in key:
            problems.append(f'feature {key!r}: names must not contain "/"')
        if not {'dtype', 'shape', 'names'} <= set(spec):
            problems.append(f'feature {key!r}: needs dtype, shape and names')
    if problems:
        return problems
    episodes_path = root / EPISODES_PATH
    if not episodes_path.is_file():
        return [f'{EPISODES_PATH} not found']
    episodes = pq.read_table(episodes_path).to_pylist()
    missing = [c for c in EPISODE_COLUMNS if episodes and c not in episodes[0]]
    if missing:
        return [f'{EPISODES_PATH}: missing columns {missing}']
    tasks_path = root / 'meta' / 'tasks.parquet'
    tasks = {r['task']: r['task_index'] for r in pq.read_table(tasks_path).to_pylist()} \
        if tasks_path.is_file() else None
    if tasks is None:
        problems.append('meta/tasks.parquet not found')
    if [e['episode_index'] for e in episodes] != list(range(len(episodes))):
        problems.append('episodes: episode_index is not 0..N-1 in order')
    if len(episodes) != info['total_episodes']:
        problems.append(f'info.json total_episodes {info["total_episodes"]} but '
                        f'{len(episodes)} episode rows')
    expected_from = 0
    for e in episodes:
        if e['dataset_from_index'] != expected_from or \
                e['dataset_to_index'] - e['dataset_from_index'] != e['length']:
            problems.append(f'episode {e["episode_index"]}: index range '
                            f'[{e["dataset_from_index"]}, {e["dataset_to_index"]}) does not '
                            f'continue at {expected_from} with length {e["length"]}')
        expected_from = e['dataset_to_index']
        if tasks is not None and e['tasks'][0] not in tasks:
            problems.append(f'episode {e["episode_index"]}: task {e["tasks"][0]!r} not in '
                            f'tasks.parquet')
    if expected_from != info['total_frames']:
        problems.append(f'info.json total_frames {info["total_frames"]}, episodes cover '
                        f'{expected_from}')
    stats_path = root / 'meta' / 'stats.json'
    stats = json.loads(stats_path.read_text()) if stats_path.is_file() else None
    if stats is None:
        problems.append('meta/stats.json not found')
    else:
        for key in ('observation.state', 'action'):
            if key in features and not set(STAT_NAMES) <= set(stats.get(key, {})):
                problems.append(f'stats.json: {key} lacks some of {STAT_NAMES}')
    problems += _check_data(root, info, episodes, tasks)
    return problems


def _check_data(root: Path, info: dict, episodes: list[dict], tasks: dict | None) -> list[str]:
    problems = []
    features = info['features']
    columns = {k: v for k, v in features.items() if v['dtype'] != 'video'}
    files = sorted({(e['data/chunk_index'], e['data/file_index']) for e in episodes})
    by_file = {f: [e for e in episodes if (e['data/chunk_index'], e['data/file_index']) == f]
               for f in files}
    fps = float(info['fps'])
    for chunk, file in files:
        path = root / DATA_PATH.format(chunk_index=chunk, file_index=file)
        if not path.is_file():
            problems.append(f'{path.relative_to(root)} is missing')
            continue
        schema = pq.read_schema(path)
        for key, spec in columns.items():
            if key not in schema.names:
                problems.append(f'{path.relative_to(root)}: no column {key!r}')
            elif not schema.field(key).type.equals(arrow_type(spec)):
                problems.append(f'{path.relative_to(root)}: column {key!r} is '
                                f'{schema.field(key).type}, expected {arrow_type(spec)}')
        if b'huggingface' not in (schema.metadata or {}):
            problems.append(f'{path.relative_to(root)}: no "huggingface" schema metadata')
        table = pq.read_table(path, columns=[c for c in INDEX_COLUMNS if c in schema.names])
        index = table['index'].to_numpy()
        for e in by_file[(chunk, file)]:
            rows = np.flatnonzero((index >= e['dataset_from_index'])
                                  & (index < e['dataset_to_index']))
            name = f'episode {e["episode_index"]}'
            if rows.size != e['length'] or (rows.size and np.any(np.diff(index[rows]) != 1)):
                problems.append(f'{name}: {rows.size} contiguous rows in {path.name}, '
                                f'expected {e["length"]}')
                continue
            part = table.take(rows)
            if np.any(part['episode_index'].to_numpy() != e['episode_index']):
                problems.append(f'{name}: rows carry another episode_index')
            frame_index = part['frame_index'].to_numpy()
            if not np.array_equal(frame_index, np.arange(e['length'])):
                problems.append(f'{name}: frame_index is not 0..{e["length"] - 1}')
            if np.max(np.abs(part['timestamp'].to_numpy() - frame_index / fps)) > 1e-4:
                problems.append(f'{name}: timestamp != frame_index / fps (to 1e-4 s)')
            if tasks is not None and np.any(part['task_index'].to_numpy()
                                            != tasks.get(e['tasks'][0], -1)):
                problems.append(f'{name}: task_index does not match tasks.parquet')
            problems += _check_images(path, rows[[0, -1]], columns, name)
    return problems


def _check_images(path: Path, rows: np.ndarray, columns: dict, name: str) -> list[str]:
    cams = [k for k, v in columns.items() if v['dtype'] == 'image']
    if not cams:
        return []
    table = pq.read_table(path, columns=cams).take(rows)
    problems = []
    for cam in cams:
        for value in table[cam].to_pylist():
            try:
                image = decode_bytes(value['bytes'])
            except (ImageCodecError, TypeError):
                problems.append(f'{name}: {cam} bytes do not decode')
                continue
            if list(image.shape) != list(columns[cam]['shape']):
                problems.append(f'{name}: {cam} is {list(image.shape)}, declared '
                                f'{columns[cam]["shape"]}')
    return problems
