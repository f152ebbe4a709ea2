# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Small LeRobot v3.0 datasets written directly (no bags), for trainer tests.

Each episode's joints follow a phase that a bar in both camera images shows, so a model can
learn the next joint positions from the images: the loss has something to fall towards.
"""
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from remem_vla_ros.data.image_codec import encode
from remem_vla_ros.data.lerobot import (EXPERT_KEY, DatasetWriter, EpisodeRecord, IMAGE_STRUCT,
                                        camera_key, capture_key, data_schema, make_features)
from remem_vla_ros.data.stats import compute_stats, image_stats

JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
          'wrist_2_joint', 'wrist_3_joint')
CAMERAS = ('wrist', 'third_person')


def frame(phase: float, camera: int, size: int) -> np.ndarray:
    image = np.full((size, size, 3), 40 + 80 * camera, np.uint8)
    x = int(phase * (size - 4)) % (size - 4)
    image[:, x:x + 4] = 255
    return image


def write_dataset(root: Path, lengths=(12, 7, 9, 15, 5, 10), size: int = 32,
                  cameras=CAMERAS, drop_feature: str | None = None,
                  still_joint: int | None = None,
                  policy_frames: dict[int, int] | None = None,
                  tasks: tuple[str, ...] = ('follow the bar',),
                  shared_frames: int = 0) -> Path:
    """:param still_joint: that joint held at -pi/2 with microradians of round-off, as the
        simulated expert's wrist_2.
    :param policy_frames: episode -> how many of its first frames the policy drove (a
        takeover demo's is_expert_action false); the rest, and other episodes, the expert.
    :param tasks: episode e's instruction is tasks[e % len(tasks)].
    :param shared_frames: every episode's joints are zero over its first ``shared_frames``
        states (one move all episodes share before they part, as long_horizon's to READY)."""
    state_names = (*JOINTS, 'gripper')
    features = make_features(cameras, size, state_names, state_names)
    if drop_feature:
        features.pop(drop_feature)
    writer = DatasetWriter(root, features, 10.0, 'ur5', {'joint_names': list(JOINTS)})
    schema = data_schema(features)
    written = []
    for e, n in enumerate(lengths):
        phase = (np.arange(n + 1) + 3 * e) / 17.0
        joints = 0.5 * np.sin(2 * np.pi * phase[:, None] + np.arange(6))
        joints[:shared_frames] = 0.0
        if still_joint is not None:
            joints[:, still_joint] = -np.pi / 2 + 1e-6 * np.sin(7 * phase)
        gripper = (np.sin(2 * np.pi * phase) > 0).astype(np.float64)[:, None]
        states = np.concatenate([joints, gripper], 1).astype(np.float32)
        task = tasks[e % len(tasks)]
        placement = writer.place(n, task)
        images = {c: [encode(frame(phase[k], i, size), 'jpeg') for k in range(n)]
                  for i, c in enumerate(cameras)}
        columns = {camera_key(c): pa.array([{'bytes': b, 'path': None} for b in images[c]],
                                           IMAGE_STRUCT) for c in cameras}
        columns['observation.state'] = pa.array(states[:-1].tolist(), pa.list_(pa.float32(), 7))
        columns['action'] = pa.array(states[1:].tolist(), pa.list_(pa.float32(), 7))
        columns[EXPERT_KEY] = pa.array(np.arange(n) >= (policy_frames or {}).get(e, 0))
        for c in (*cameras, 'joint_states'):
            columns[capture_key(c)] = pa.array(np.arange(n) / 10.0)
        columns['timestamp'] = pa.array((np.arange(n) / 10.0).astype(np.float32))
        columns['frame_index'] = pa.array(np.arange(n))
        columns['episode_index'] = pa.array(np.full(n, placement.episode_index))
        columns['index'] = pa.array(placement.first_index + np.arange(n))
        columns['task_index'] = pa.array(np.full(n, placement.task_index))
        columns = {k: v for k, v in columns.items() if k in features}
        pq.write_table(pa.table(columns, schema=schema), placement.path(root),
                       row_group_size=4)
        stats = {'observation.state': compute_stats(states[:-1]),
                 'action': compute_stats(states[1:]),
                 **{camera_key(c): image_stats(np.full((4, 3), 100, np.uint8), n)
                    for c in cameras}}
        stats = {k: v for k, v in stats.items() if k in features}
        written.append((placement, EpisodeRecord(length=n, task=task, stats=stats)))
    writer.finish(written)
    return root
