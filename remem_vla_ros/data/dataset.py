# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Reading LeRobot v3.0 image datasets (ours, or anyone's), episode by episode, in order.

Slot streaming walks each episode frame by frame, so the reader serves exactly that: an
episode's rows are contiguous in one data file, and ``frames(e)`` reads only the row groups
that hold them, one at a time, decoding images as it goes. Video-backed datasets are refused
with a clear error (their frames live in mp4 files this reader does not decode).
"""
from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from remem_vla_ros.data.image_codec import decode_bytes
from remem_vla_ros.data.lerobot import (DATA_PATH, EPISODES_PATH, EXPERT_KEY, DatasetError,
                                        read_info)

CAMERA_PREFIX = 'observation.images.'


@dataclass(frozen=True)
class EpisodeData:
    """A whole episode in memory, images still encoded (a 600-frame episode of two 256x256
    JPEG views is about 25 MB): one sequential read, then frames decode on demand."""

    images: dict[str, list[bytes]]   # camera -> encoded frames
    state: np.ndarray                # (T, S) float32
    action: np.ndarray               # (T, A) float32
    task: str
    # (T,) bool: the action is the expert's, not the policy's before a takeover
    # (data/lerobot.py EXPERT_KEY); all True for a dataset without the column.
    expert: np.ndarray

    @property
    def length(self) -> int:
        return self.state.shape[0]


@dataclass(frozen=True)
class Frame:
    """One frame of an episode."""

    images: dict[str, np.ndarray]   # camera -> (H, W, 3) uint8 RGB (bytes if decode=False)
    state: np.ndarray               # (S,) float32
    action: np.ndarray              # (A,) float32
    frame_index: int
    timestamp: float
    task: str


class LeRobotDataset:
    """A dataset directory: metadata up front, frames on demand."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.info = read_info(self.root)
        self.features: dict[str, dict[str, Any]] = self.info['features']
        videos = [k for k, v in self.features.items() if v['dtype'] == 'video']
        if videos:
            raise DatasetError(f'{self.root}: video features {videos} are not supported; '
                               f'convert to image features')
        self.fps = float(self.info['fps'])
        self.camera_names = tuple(k[len(CAMERA_PREFIX):] for k, v in self.features.items()
                                  if k.startswith(CAMERA_PREFIX) and v['dtype'] == 'image')
        for required in ('observation.state', 'action'):
            if required not in self.features:
                raise DatasetError(f'{self.root}: feature {required!r} is missing')
        episodes_path = self.root / EPISODES_PATH
        if not episodes_path.is_file():
            raise DatasetError(f'{self.root}: {EPISODES_PATH} not found')
        self.episodes = pq.read_table(episodes_path).to_pylist()
        self.episodes.sort(key=lambda e: e['episode_index'])
        stats_path = self.root / 'meta' / 'stats.json'
        self.stats: dict[str, dict[str, Any]] = (json.loads(stats_path.read_text())
                                                 if stats_path.is_file() else {})
        self._file_starts: dict[Path, list[tuple[int, int]]] = {}
        ours = self.root / 'meta' / 'remem_vla_ros.json'
        self.metadata: dict[str, Any] = json.loads(ours.read_text()) if ours.is_file() else {}

    # -- metadata ------------------------------------------------------------------------------

    @property
    def num_episodes(self) -> int:
        return len(self.episodes)

    @property
    def num_frames(self) -> int:
        return int(self.info['total_frames'])

    def episode_length(self, episode: int) -> int:
        return int(self.episodes[episode]['length'])

    def task(self, episode: int) -> str:
        return self.episodes[episode]['tasks'][0]

    @property
    def state_names(self) -> list[str] | None:
        return self.features['observation.state'].get('names')

    @property
    def image_shape(self) -> tuple[int, int, int] | None:
        if not self.camera_names:
            return None
        return tuple(self.features[CAMERA_PREFIX + self.camera_names[0]]['shape'])

    # -- frames --------------------------------------------------------------------------------

    def _data_file(self, row: dict[str, Any]) -> Path:
        return self.root / DATA_PATH.format(chunk_index=row['data/chunk_index'],
                                            file_index=row['data/file_index'])

    def _row_groups(self, path: Path) -> list[tuple[int, int]]:
        """(first global index, rows) of each row group of a data file, read once."""
        if path not in self._file_starts:
            if not path.is_file():
                raise DatasetError(f'{path} is missing')
            file = pq.ParquetFile(path)
            groups = []
            for g in range(file.num_row_groups):
                first = file.read_row_group(g, columns=['index'])['index'][0].as_py()
                groups.append((first, file.metadata.row_group(g).num_rows))
            self._file_starts[path] = groups
        return self._file_starts[path]

    def _episode_tables(self, episode: int, columns: list[str]) -> Iterator[Any]:
        """The episode's rows of ``columns``, one pyarrow table per row group, in order."""
        row = self.episodes[episode]
        path = self._data_file(row)
        start, stop = row['dataset_from_index'], row['dataset_to_index']
        file = pq.ParquetFile(path)
        for g, (first, rows) in enumerate(self._row_groups(path)):
            if first + rows <= start or first >= stop:
                continue
            lo, hi = max(start - first, 0), min(stop - first, rows)
            yield file.read_row_group(g, columns=columns).slice(lo, hi - lo)

    def read_state_action(self, episode: int) -> tuple[np.ndarray, np.ndarray]:
        """An episode's state and action columns, (T, S) and (T, A) float32, no images."""
        tables = list(self._episode_tables(episode, ['observation.state', 'action']))
        return tuple(np.concatenate([np.asarray(t[name].to_pylist(), np.float32)
                                     for t in tables]) for name in ('observation.state',
                                                                    'action'))

    def read_episode(self, episode: int) -> EpisodeData:
        """All of an episode's rows (images encoded), read group by group in order."""
        row = self.episodes[episode]
        cams = [CAMERA_PREFIX + c for c in self.camera_names]
        images: dict[str, list[bytes]] = {c: [] for c in self.camera_names}
        state, action, expert = [], [], []
        flagged = EXPERT_KEY in self.features     # datasets of other tools may lack it
        columns = [*cams, 'observation.state', 'action', *([EXPERT_KEY] if flagged else [])]
        for table in self._episode_tables(episode, columns):
            for c in self.camera_names:
                images[c] += [v['bytes'] for v in table[CAMERA_PREFIX + c].to_pylist()]
            state.append(np.asarray(table['observation.state'].to_pylist(), np.float32))
            action.append(np.asarray(table['action'].to_pylist(), np.float32))
            if flagged:
                expert.append(np.asarray(table[EXPERT_KEY].to_pylist(), bool))
        state = np.concatenate(state)
        data = EpisodeData(images=images, state=state, action=np.concatenate(action),
                           task=row['tasks'][0],
                           expert=np.concatenate(expert) if flagged else
                           np.ones(state.shape[0], bool))
        if data.length != row['length']:
            raise DatasetError(f'{self._data_file(row)}: episode {episode} has {data.length} '
                               f'rows, its metadata says {row["length"]}')
        return data

    def frames(self, episode: int, decode: bool = True,
               columns: list[str] | None = None) -> Iterator[Frame]:
        """The episode's frames in order, reading one row group at a time."""
        task = self.episodes[episode]['tasks'][0]
        cams = self.camera_names
        wanted = columns or [CAMERA_PREFIX + c for c in cams] + [
            'observation.state', 'action', 'frame_index', 'timestamp', 'index']
        for table in self._episode_tables(episode, wanted):
            state = np.asarray(table['observation.state'].to_pylist(), dtype=np.float32)
            action = np.asarray(table['action'].to_pylist(), dtype=np.float32)
            frame_index = table['frame_index'].to_pylist()
            timestamp = table['timestamp'].to_pylist()
            images = {c: table[CAMERA_PREFIX + c].to_pylist() for c in cams}
            for i in range(table.num_rows):
                yield Frame(
                    images={c: (decode_bytes(images[c][i]['bytes']) if decode
                                else images[c][i]['bytes']) for c in cams},
                    state=state[i], action=action[i], frame_index=frame_index[i],
                    timestamp=timestamp[i], task=task)
