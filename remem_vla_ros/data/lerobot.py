# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The LeRobot v3.0 dataset layout (REFERENCE.md), written with pyarrow + json, and its check.

    DIR/meta/info.json                          codebase_version v3.0, fps, features, totals
    DIR/meta/stats.json                         per feature min/max/mean/std/count/q01..q99
    DIR/meta/tasks.parquet                      task string (index) -> task_index
    DIR/meta/episodes/chunk-000/file-000.parquet  one row per episode, with per-episode stats
    DIR/meta/remem_vla_ros.json                 ours: joint/camera names, sources with sha256
    DIR/data/chunk-XXX/file-YYY.parquet         the frames of one episode, in order

Cameras are ``image`` features: encoded bytes inside the parquet (struct {bytes, path}), so a
frame is one sequential read. We write one data file per episode (v3.0 lets an episode name its
file), so episodes are written in parallel straight into their final files; a 600-frame episode
of two 256x256 JPEG views is about 25 MB, under the 100 MB file target. info.json is written
last: without it nothing here is a dataset.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from remem_vla_ros.data.stats import STAT_NAMES, aggregate_stats

CODEBASE_VERSION = 'v3.0'
CHUNKS_SIZE = 1000
DATA_FILES_SIZE_MB = 100
VIDEO_FILES_SIZE_MB = 200
DATA_PATH = 'data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet'
EPISODES_PATH = 'meta/episodes/chunk-000/file-000.parquet'
INDEX_FEATURES = ('timestamp', 'frame_index', 'episode_index', 'index', 'task_index')
IMAGE_STRUCT = pa.struct([('bytes', pa.binary()), ('path', pa.string())])
ROW_GROUP_ROWS = 64   # about 2.5 MB of JPEG frames: sequential reads, bounded memory


class DatasetError(RuntimeError):
    """A dataset is missing, malformed, or does not fit what it is used with."""


def camera_key(name: str) -> str:
    return f'observation.images.{name}'


def capture_key(name: str) -> str:
    """Extra column: when the stream's message was really captured (header or receive time)."""
    return f'capture_time.{name}'


# Extra column: whether the frame's action is the expert's (a demo, or after a takeover) rather
# than the policy's own (before an HG-DAgger takeover); bag/episode.py says how it is read.
EXPERT_KEY = 'is_expert_action'


def make_features(camera_names: tuple[str, ...], image_size: int, state_names: tuple[str, ...],
                  action_names: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """info.json ``features`` for our datasets, in column order."""
    features: dict[str, dict[str, Any]] = {}
    for cam in camera_names:
        features[camera_key(cam)] = {'dtype': 'image', 'shape': [image_size, image_size, 3],
                                     'names': ['height', 'width', 'channels']}
    features['observation.state'] = {'dtype': 'float32', 'shape': [len(state_names)],
                                     'names': list(state_names)}
    features['action'] = {'dtype': 'float32', 'shape': [len(action_names)],
                          'names': list(action_names)}
    features[EXPERT_KEY] = {'dtype': 'bool', 'shape': [1], 'names': None}
    for cam in (*camera_names, 'joint_states'):
        features[capture_key(cam)] = {'dtype': 'float64', 'shape': [1], 'names': None}
    features['timestamp'] = {'dtype': 'float32', 'shape': [1], 'names': None}
    for name in ('frame_index', 'episode_index', 'index', 'task_index'):
        features[name] = {'dtype': 'int64', 'shape': [1], 'names': None}
    return features


def arrow_type(spec: dict[str, Any]) -> pa.DataType:
    if spec['dtype'] == 'image':
        return IMAGE_STRUCT
    if spec['dtype'] == 'video':
        raise DatasetError('video features have no data column')
    scalar = pa.from_numpy_dtype(spec['dtype'])
    shape = spec['shape']
    return scalar if list(shape) == [1] else pa.list_(scalar, int(shape[0]))


def hf_feature(spec: dict[str, Any]) -> dict[str, Any]:
    """The Hugging Face datasets feature JSON LeRobot puts in the parquet schema metadata."""
    if spec['dtype'] == 'image':
        return {'_type': 'Image'}
    value = {'dtype': spec['dtype'], '_type': 'Value'}
    if list(spec['shape']) == [1]:
        return value
    return {'feature': value, 'length': int(spec['shape'][0]), '_type': 'Sequence'}


def data_schema(features: dict[str, dict[str, Any]]) -> pa.Schema:
    columns = {k: v for k, v in features.items() if v['dtype'] != 'video'}
    metadata = {'huggingface': json.dumps({'info': {'features': {
        k: hf_feature(v) for k, v in columns.items()}}})}
    return pa.schema([(k, arrow_type(v)) for k, v in columns.items()], metadata=metadata)


@dataclass
class EpisodeRecord:
    """One episode's row in meta/episodes, before its place in the dataset is final."""

    length: int
    task: str
    stats: dict[str, dict[str, list]]     # feature -> stats
    source: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Placement:
    """Where an episode goes: its indices and its data file (one file per episode, so
    episodes can be written in parallel, each straight into its final file)."""

    episode_index: int
    first_index: int                      # global ``index`` of its first frame
    task_index: int
    chunk: int
    file: int

    def path(self, root: Path) -> Path:
        return Path(root) / DATA_PATH.format(chunk_index=self.chunk, file_index=self.file)


class DatasetWriter:
    """Builds a dataset in a staging directory: ``place`` episodes (indices, file), let them be
    written (in any order, in parallel), then ``finish`` with the records of those written.

    If some placed episodes were never written (a bag failed while writing frames), ``finish``
    renumbers the later ones and rewrites their index columns, so indices stay contiguous.
    """

    def __init__(self, root: Path, features: dict[str, dict[str, Any]], fps: float,
                 robot_type: str, metadata: dict[str, Any]) -> None:
        self.root = Path(root)
        self.features = features
        self.fps = fps
        self.robot_type = robot_type
        self.metadata = metadata
        self.schema = data_schema(features)
        self.episodes: list[dict[str, Any]] = []      # rows already final (appended-to data)
        self.tasks: dict[str, int] = {}
        self.sources: list[dict[str, Any]] = []
        self._placed: list[Placement] = []
        self._next_index = 0
        self._next_file = 0                           # chunk * CHUNKS_SIZE + file

    @classmethod
    def extend(cls, root: Path, existing: Path, features: dict[str, dict[str, Any]],
               fps: float, robot_type: str, metadata: dict[str, Any]) -> DatasetWriter:
        """A writer whose staging ``root`` starts as a copy (hard links) of ``existing``."""
        info = read_info(existing)
        if abs(info['fps'] - fps) > 1e-9 or info['features'] != features:
            differ = sorted(k for k in set(info['features']) | set(features)
                            if info['features'].get(k) != features.get(k))
            raise DatasetError(f'{existing}: cannot append, its fps/features differ from this '
                               f'conversion (fps {info["fps"]} vs {fps}; features differing: '
                               f'{", ".join(differ) or "none"}); convert into a new directory '
                               f'instead')
        writer = cls(root, features, fps, robot_type, metadata)
        for path in sorted(existing.rglob('*')):
            target = root / path.relative_to(existing)
            if path.is_dir():
                target.mkdir(parents=True, exist_ok=True)
            elif path.relative_to(existing).parts[0] != 'meta':
                target.parent.mkdir(parents=True, exist_ok=True)
                target.hardlink_to(path)    # existing files are never rewritten
        writer.episodes = pq.read_table(existing / EPISODES_PATH).to_pylist()
        tasks = pq.read_table(existing / 'meta/tasks.parquet').to_pylist()
        writer.tasks = {t['task']: t['task_index'] for t in tasks}
        ours = existing / 'meta/remem_vla_ros.json'
        if ours.exists():
            writer.sources = json.loads(ours.read_text()).get('sources', [])
        writer._next_index = info['total_frames']
        writer._next_file = 1 + max(e['data/chunk_index'] * CHUNKS_SIZE + e['data/file_index']
                                    for e in writer.episodes)
        return writer

    def place(self, length: int, task: str) -> Placement:
        chunk, file = divmod(self._next_file, CHUNKS_SIZE)
        placement = Placement(episode_index=len(self.episodes) + len(self._placed),
                              first_index=self._next_index,
                              task_index=self.tasks.setdefault(task, len(self.tasks)),
                              chunk=chunk, file=file)
        self._placed.append(placement)
        self._next_index += length
        self._next_file += 1
        placement.path(self.root).parent.mkdir(parents=True, exist_ok=True)
        return placement

    def finish(self, written: list[tuple[Placement, EpisodeRecord]]) -> None:
        """Write the meta files for the episodes that were written; info.json last, so only a
        finished dataset has one."""
        written = sorted(written, key=lambda pr: pr[0].episode_index)
        episode_index = len(self.episodes)
        index = self.episodes[-1]['dataset_to_index'] if self.episodes else 0
        for placement, record in written:
            if (placement.episode_index, placement.first_index) != (episode_index, index):
                self._renumber(placement, episode_index, index)
            row = {'episode_index': episode_index, 'tasks': [record.task],
                   'length': record.length, 'data/chunk_index': placement.chunk,
                   'data/file_index': placement.file, 'dataset_from_index': index,
                   'dataset_to_index': index + record.length,
                   'meta/episodes/chunk_index': 0, 'meta/episodes/file_index': 0}
            for feature, stats in record.stats.items():
                for stat in STAT_NAMES:
                    row[f'stats/{feature}/{stat}'] = stats[stat]
            self.episodes.append(row)
            if record.source:
                self.sources.append({'episode_index': episode_index, **record.source})
            episode_index += 1
            index += record.length
        if not written:
            raise DatasetError('no episodes to write')
        meta = self.root / 'meta'
        (meta / 'episodes/chunk-000').mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_pylist(self.episodes), self.root / EPISODES_PATH)
        tasks = sorted(self.tasks.items(), key=lambda kv: kv[1])
        pq.write_table(pa.table({'task_index': pa.array([i for _, i in tasks], pa.int64()),
                                 'task': [t for t, _ in tasks]}), meta / 'tasks.parquet')
        stats = {}
        for feature in self.features:
            parts = [_episode_stats(e, feature) for e in self.episodes]
            if parts and all(p is not None for p in parts):
                stats[feature] = aggregate_stats(parts)
        (meta / 'stats.json').write_text(json.dumps(stats, indent=2))
        (meta / 'remem_vla_ros.json').write_text(json.dumps(
            {**self.metadata, 'sources': self.sources}, indent=2))
        info = {
            'codebase_version': CODEBASE_VERSION, 'robot_type': self.robot_type,
            'total_episodes': len(self.episodes), 'total_frames': index,
            'total_tasks': len(self.tasks), 'chunks_size': CHUNKS_SIZE,
            'data_files_size_in_mb': DATA_FILES_SIZE_MB,
            'video_files_size_in_mb': VIDEO_FILES_SIZE_MB, 'fps': self.fps,
            'splits': {'train': f'0:{len(self.episodes)}'}, 'data_path': DATA_PATH,
            'video_path': None, 'features': self.features}
        (meta / 'info.json').write_text(json.dumps(info, indent=2))

    def _renumber(self, placement: Placement, episode_index: int, first_index: int) -> None:
        """Rewrite one episode file's episode_index and index columns (rare: after a failure)."""
        path = placement.path(self.root)
        table = pq.read_table(path)
        n = table.num_rows
        for name, values in (('episode_index', pa.array([episode_index] * n, pa.int64())),
                             ('index', pa.array(range(first_index, first_index + n),
                                                pa.int64()))):
            table = table.set_column(table.schema.get_field_index(name), name, values)
        pq.write_table(table.cast(self.schema), path, row_group_size=ROW_GROUP_ROWS)


def _episode_stats(row: dict[str, Any], feature: str) -> dict[str, list] | None:
    if f'stats/{feature}/count' not in row:
        return None
    return {stat: row[f'stats/{feature}/{stat}'] for stat in STAT_NAMES}


def read_info(root: Path) -> dict[str, Any]:
    path = Path(root) / 'meta' / 'info.json'
    if not path.is_file():
        raise DatasetError(f'{root} is not a LeRobot dataset: meta/info.json not found')
    try:
        info = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise DatasetError(f'{path}: not valid JSON ({error})') from None
    if info.get('codebase_version') != CODEBASE_VERSION:
        raise DatasetError(f'{path}: codebase_version {info.get("codebase_version")!r}, only '
                           f'{CODEBASE_VERSION} is supported')
    return info
