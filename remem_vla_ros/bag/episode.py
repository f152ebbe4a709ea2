# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""One bag -> its episodes as part files: the two passes of bag2dataset.

Pass 1 (``index_bag``) reads every message of the profile's topics once, keeping only small
things: stamps (read from the CDR header without deserialising images), joint positions,
gripper values, the instruction, episode markers, interventions. The grid, the selection of
messages, staleness and actions are computed from that alone (a picklable BagPlan). The
converter then gives each episode its final place in the dataset, and pass 2 (``write_frames``)
reads the camera topics again, decodes only the selected images, and streams rows in frame
order straight into the episode's data file, holding a few frames at a time: memory does not
grow with the bag's length, and no byte is copied twice.

Action at grid point t = the state at t + 1 (six absolute joint positions and the binary
gripper), so an episode of G grid points has G - 1 frames.

Who drove each frame (``is_expert_action``): in a bag with the profile's intervention topic
(std_msgs/Bool, HG-DAgger style: True while the expert drives), the last value received at or
before the frame's grid point, False before the first; a bag without the topic is a plain
demo, all expert. Training gives the policy's frames no action loss: their actions are what
the policy did, not what it should have done.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from remem_vla_ros.bag.images import IMAGE_TYPES, ImageError, to_stored
from remem_vla_ros.bag.profile import BagProfile
from remem_vla_ros.bag.reading import Bag, BagError, bag_sha256, header_stamp_ns
from remem_vla_ros.bag.sync import (first_decrease, held, longest_fresh_run, make_grid,
                                    select, stale_stretches)
from remem_vla_ros.control.gripper import Hysteresis
from remem_vla_ros.data.image_codec import ImageCodecError
from remem_vla_ros.data.lerobot import (ROW_GROUP_ROWS, EpisodeRecord, IMAGE_STRUCT,
                                        EXPERT_KEY, Placement, camera_key, capture_key,
                                        data_schema)
from remem_vla_ros.data.stats import compute_stats, image_stats

JOINT_STATE = 'sensor_msgs/msg/JointState'
GRIPPER_TYPES = ('std_msgs/msg/Float64MultiArray', 'std_msgs/msg/Float64')
STRING = 'std_msgs/msg/String'
BOOL = 'std_msgs/msg/Bool'


@dataclass
class Stream:
    """One topic after pass 1."""

    topic: str
    stamps: list[int] = field(default_factory=list)       # the chosen time source, ns
    values: list[Any] = field(default_factory=list)       # per message, stream-specific


@dataclass
class EpisodeReport:
    """What happened to one episode of a bag, for the summary."""

    bag: str
    episode: int
    frames: int = 0
    policy_frames: int = 0                    # frames the policy drove (intervention topic)
    dropped: str | None = None                # why the episode was dropped, if it was
    stale: list[tuple[float, float]] = field(default_factory=list)   # (start, end) s
    cut: tuple[int, int] | None = None        # grid range kept by on_stale=cut
    rates_hz: dict[str, float] = field(default_factory=dict)


@dataclass
class BagPlan:
    """Pass 1's result for one bag: everything pass 2 needs, and what to report."""

    path: Path
    sha256: str
    task: str
    cams: dict[str, str]                  # camera name -> topic
    types: dict[str, str]                 # topic -> message type
    plans: list[dict[str, Any]]           # per episode in the bag; kept ones have 'grid'

    @property
    def kept(self) -> list[dict[str, Any]]:
        return [p for p in self.plans if 'grid' in p]

    @property
    def reports(self) -> list[EpisodeReport]:
        return [p['report'] for p in self.plans]


def _index_pass(bag: Bag, profile: BagProfile) -> dict[str, Any]:
    cams = {name: cam.topic for name, cam in profile.cameras.items()}
    types = {}
    for name, topic in cams.items():
        types[topic] = bag.require(topic, f'camera {name}')
        if types[topic] not in IMAGE_TYPES:
            raise BagError(f'{bag.path}: topic {topic} (camera {name}) has type '
                           f'{types[topic]}, expected one of {IMAGE_TYPES}')
    js = profile.joint_states_topic
    types[js] = bag.require(js, 'joint states')
    if types[js] != JOINT_STATE:
        raise BagError(f'{bag.path}: topic {js} has type {types[js]}, expected {JOINT_STATE}')
    g = profile.gripper
    if g.command_topic:
        types[g.command_topic] = bag.require(g.command_topic, 'gripper command')
        if types[g.command_topic] not in GRIPPER_TYPES:
            raise BagError(f'{bag.path}: topic {g.command_topic} has type '
                           f'{types[g.command_topic]}, expected one of {GRIPPER_TYPES}')
    optional = [t for t in (profile.instruction_topic, profile.episode_marker_topic,
                            profile.intervention_topic) if t and t in bag.topics]
    for topic, expected in ((profile.instruction_topic, STRING),
                            (profile.intervention_topic, BOOL)):
        if topic in optional and bag.topics[topic] != expected:
            raise BagError(f'{bag.path}: topic {topic} has type {bag.topics[topic]}, '
                           f'expected {expected}')
    if profile.episode_marker_topic and profile.episode_marker_topic not in bag.topics:
        bag.require(profile.episode_marker_topic, 'episode markers')
    streams = {t: Stream(t) for t in [*cams.values(), js, *([g.command_topic]
                                                             if g.command_topic else [])]}
    header_time = profile.time_source == 'header'
    instruction = None
    markers: list[int] = []
    # None: the bag has no intervention topic (a plain demo); else (receive ns, expert drives).
    interventions: list[tuple[int, bool]] | None = \
        [] if profile.intervention_topic in optional else None
    joint_columns: dict[tuple[str, ...], list[int]] = {}
    wanted = [*profile.joint_names, *([g.joint] if g.joint else [])]
    for topic, receive_ns, raw in bag.messages([*streams, *optional]):
        if topic == profile.episode_marker_topic:
            markers.append(receive_ns)
            continue
        if topic == profile.instruction_topic:
            if instruction is None:
                instruction = bag.deserialize(raw, STRING, topic).data
            continue
        if topic == profile.intervention_topic:
            # std_msgs carry no header: receive time, as for the gripper command topic.
            interventions.append((receive_ns, bool(bag.deserialize(raw, BOOL, topic).data)))
            continue
        stream = streams[topic]
        if topic == js:
            msg = bag.deserialize(raw, JOINT_STATE, topic)
            names = tuple(msg.name)
            if names not in joint_columns:
                missing = [n for n in wanted if n not in names]
                if missing:
                    raise BagError(f'{bag.path}: topic {js}: joints {missing} of the profile '
                                   f'are not in the message (it has {list(names)}); set '
                                   f'joint_names / gripper.joint or --gripper-joint')
                joint_columns[names] = [names.index(n) for n in wanted]
            positions = np.asarray(msg.position, dtype=np.float64)
            if positions.shape[0] != len(names):
                raise BagError(f'{bag.path}: topic {js}: {len(names)} names but '
                               f'{positions.shape[0]} positions')
            stream.values.append(positions[joint_columns[names]])
            stamp = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                     if header_time else receive_ns)
        elif topic == g.command_topic:
            msg = bag.deserialize(raw, types[topic], topic)
            data = np.atleast_1d(np.asarray(msg.data, dtype=np.float64))
            if data.size == 0:
                raise BagError(f'{bag.path}: topic {topic}: an empty gripper command')
            stream.values.append(float(data[0]))
            stamp = receive_ns   # std_msgs carry no header
        else:
            stamp = header_stamp_ns(raw) if header_time else receive_ns
        stream.stamps.append(stamp)
    for topic, stream in streams.items():
        if not stream.stamps and topic != g.command_topic:
            raise BagError(f'{bag.path}: topic {topic} has no messages')
        bad = first_decrease(np.asarray(stream.stamps, dtype=np.int64))
        if bad is not None:
            raise BagError(f'{bag.path}: topic {topic}: message {bad} is stamped '
                           f'{(stream.stamps[bad - 1] - stream.stamps[bad]) / 1e6:.1f} ms before '
                           f'the one before it (non-monotonic {profile.time_source} stamps); '
                           f'try --time-source receive')
    return {'cams': cams, 'types': types, 'streams': streams, 'instruction': instruction,
            'markers': markers, 'interventions': interventions}


def expert_at(interventions: list[tuple[int, bool]] | None, grid: np.ndarray) -> np.ndarray:
    """Per grid point, whether the expert drove: the last intervention message at or before
    it (False before the first); all True for a bag without the topic (None)."""
    if interventions is None:
        return np.ones(grid.shape, dtype=bool)
    if not interventions:
        return np.zeros(grid.shape, dtype=bool)
    # Receive stamps, in the bag's time order (Bag.messages): already non-decreasing.
    return held(np.array([ns for ns, _ in interventions], dtype=np.int64),
                np.array([v for _, v in interventions], dtype=bool), grid, False)


def _gripper_series(index: dict[str, Any], profile: BagProfile) -> tuple[np.ndarray, np.ndarray]:
    """(stamps, binary) of the gripper state, hysteresis applied in time order at full rate."""
    g = profile.gripper
    binarize = Hysteresis(g.threshold, g.hysteresis)
    if g.command_topic:
        stream = index['streams'][g.command_topic]
        values = stream.values
    else:
        stream = index['streams'][profile.joint_states_topic]
        values = [v[-1] for v in stream.values]
    return (np.asarray(stream.stamps, dtype=np.int64),
            np.array([binarize(v) for v in values], dtype=np.float32))


def plan_episodes(bag: Bag, profile: BagProfile, index: dict[str, Any]) -> list[dict[str, Any]]:
    """Grid, selections and state/action arrays per episode; stale handling applied."""
    cams, streams = index['cams'], index['streams']
    js = profile.joint_states_topic
    g_stamps, g_binary = _gripper_series(index, profile)
    stamps = {t: np.asarray(s.stamps, dtype=np.int64) for t, s in streams.items()}
    joints = np.asarray(streams[js].values, dtype=np.float64)[:, :len(profile.joint_names)]
    bounds = sorted(index['markers']) if profile.episode_marker_topic else []
    if profile.episode_marker_topic and not bounds:
        raise BagError(f'{bag.path}: topic {profile.episode_marker_topic} (episode markers) '
                       f'has no messages')
    segments = ([(b, e) for b, e in zip(bounds, bounds[1:] + [np.iinfo(np.int64).max])]
                if bounds else [(np.iinfo(np.int64).min, np.iinfo(np.int64).max)])
    max_age = {cams[name]: cam.max_age_s for name, cam in profile.cameras.items()}
    max_age[js] = profile.joint_states_max_age_s
    plans = []
    for number, (begin, end) in enumerate(segments):
        report = EpisodeReport(bag=str(bag.path), episode=number)
        inside = {t: s[(s >= begin) & (s < end)] for t, s in stamps.items() if t in max_age}
        empty = [t for t, s in inside.items() if s.size == 0]
        if empty:
            report.dropped = f'no messages on {empty} in this episode'
            plans.append({'report': report})
            continue
        for t, s in inside.items():
            span = (s[-1] - s[0]) / 1e9
            report.rates_hz[t] = round((s.size - 1) / span, 1) if span > 0 else 0.0
        grid = make_grid([int(s[0]) for s in inside.values()],
                         [int(s[-1]) for s in inside.values()], profile.fps)
        selections = {t: select(stamps[t], grid) for t in max_age}
        stale = np.zeros(grid.shape, dtype=bool)
        for t, sel in selections.items():
            stale |= sel.age_s > max_age[t]
        report.stale = stale_stretches(stale, grid)
        keep = (0, grid.size)
        if stale.any():
            if profile.on_stale == 'fail':
                raise BagError(f'{bag.path}: stale streams at {report.stale} s (beyond '
                               f'max_age_s); on_stale=fail')
            if profile.on_stale == 'drop':
                report.dropped = f'stale at {report.stale} s (on_stale=drop)'
                plans.append({'report': report})
                continue
            keep = longest_fresh_run(stale)
            report.cut = keep
        a, b = keep
        if b - a < 2:
            report.dropped = f'{b - a} usable grid points, need at least 2'
            plans.append({'report': report})
            continue
        grid = grid[a:b]
        sel = {t: s.index[a:b] for t, s in selections.items()}
        # No gripper message yet (a command topic before the first command) reads as open.
        gripper = held(g_stamps, g_binary, grid, 0.0)
        state = np.concatenate([joints[sel[js]], gripper[:, None]], 1).astype(np.float32)
        expert = expert_at(index['interventions'], grid)[:-1]
        report.policy_frames = int((~expert).sum())
        plans.append({
            'report': report, 'grid': grid, 'selection': sel,
            'state': state[:-1], 'action': state[1:], 'expert': expert,
            'capture': {**{name: stamps[topic][sel[topic]][:-1] / 1e9
                           for name, topic in cams.items()},
                        'joint_states': stamps[js][sel[js]][:-1] / 1e9}})
        report.frames = int(state.shape[0] - 1)
    return plans


class _EpisodeWriter:
    """Rows of one episode, in order, into its data file, a row group at a time."""

    def __init__(self, path: Path, features: dict, plan: dict[str, Any], fps: float,
                 placement: Placement, camera_names: list[str]) -> None:
        self.path = path
        self.schema = data_schema(features)
        self.writer = pq.ParquetWriter(path, self.schema)
        self.plan = plan
        self.fps = fps
        self.placement = placement
        self.camera_names = camera_names
        self.pending: dict[int, dict[str, bytes]] = {}
        self.rows: list[dict[str, bytes]] = []
        self.next = 0

    def put(self, k: int, camera: str, data: bytes) -> None:
        self.pending.setdefault(k, {})[camera] = data
        while self.next in self.pending and len(self.pending[self.next]) == len(
                self.camera_names):
            self.rows.append(self.pending.pop(self.next))
            self.next += 1
            if len(self.rows) == ROW_GROUP_ROWS:
                self.flush()

    def flush(self) -> None:
        if not self.rows:
            return
        start = self.next - len(self.rows)
        ks = np.arange(start, self.next)
        p, n = self.plan, len(ks)
        columns = {}
        for cam in self.camera_names:
            columns[camera_key(cam)] = pa.array(
                [{'bytes': r[cam], 'path': None} for r in self.rows], IMAGE_STRUCT)
        columns['observation.state'] = pa.FixedSizeListArray.from_arrays(
            pa.array(p['state'][ks].reshape(-1)), p['state'].shape[1])
        columns['action'] = pa.FixedSizeListArray.from_arrays(
            pa.array(p['action'][ks].reshape(-1)), p['action'].shape[1])
        columns[EXPERT_KEY] = pa.array(p['expert'][ks], pa.bool_())
        for name, values in p['capture'].items():
            columns[capture_key(name)] = pa.array(values[ks], pa.float64())
        columns['timestamp'] = pa.array((ks / self.fps).astype(np.float32))
        columns['frame_index'] = pa.array(ks, pa.int64())
        columns['episode_index'] = pa.array(np.full(n, self.placement.episode_index))
        columns['index'] = pa.array(self.placement.first_index + ks, pa.int64())
        columns['task_index'] = pa.array(np.full(n, self.placement.task_index))
        self.writer.write_table(pa.table(columns, schema=self.schema))
        self.rows = []

    def close(self) -> int:
        self.flush()
        self.writer.close()
        return self.next


def write_frames(plan: BagPlan, profile: BagProfile, features: dict, root: Path,
                 placements: list[Placement]) -> list[EpisodeRecord]:
    """Pass 2: stream the selected frames of the bag's kept episodes into their data files.

    :param placements: one per kept episode, in order.
    :return: the episodes' records (length, task, stats, source), in the same order.
    """
    cams, types = plan.cams, plan.types
    kept = plan.kept
    topic_camera = {topic: name for name, topic in cams.items()}
    # (camera, message ordinal) -> [(episode, frame)]: a frame may reuse a message.
    needed: dict[tuple[str, int], list[tuple[int, int]]] = {}
    writers = []
    pixels: list[dict[str, list[np.ndarray]]] = []
    for e, (episode, placement) in enumerate(zip(kept, placements)):
        frames = episode['state'].shape[0]
        for name, topic in cams.items():
            for k, ordinal in enumerate(episode['selection'][topic][:frames]):
                needed.setdefault((name, int(ordinal)), []).append((e, k))
        writers.append(_EpisodeWriter(placement.path(root), features, episode, profile.fps,
                                      placement, list(cams)))
        pixels.append({name: [] for name in cams})
    ordinal = dict.fromkeys(cams, -1)
    source_size: dict[str, tuple[int, int]] = {}
    size = profile.image_size
    with Bag(plan.path) as bag:
        for topic, _, raw in bag.messages(list(cams.values())):
            name = topic_camera[topic]
            ordinal[name] += 1
            targets = needed.pop((name, ordinal[name]), None)
            if targets is None:
                continue
            msg = bag.deserialize(raw, types[topic], topic)
            try:
                data, sample, shape = to_stored(msg, types[topic], size, profile.image_format,
                                                profile.jpeg_quality)
            except (ImageError, ImageCodecError) as error:
                raise BagError(f'{bag.path}: topic {topic}: message {ordinal[name]}: '
                               f'{error}') from None
            if source_size.setdefault(name, shape) != shape:
                raise BagError(f'{bag.path}: topic {topic}: image size changed mid-bag from '
                               f'{source_size[name][1]}x{source_size[name][0]} to {shape[1]}x'
                               f'{shape[0]} at message {ordinal[name]}')
            for e, k in targets:
                writers[e].put(k, name, data)
                pixels[e][name].append(sample)
    if needed:
        (name, missing), _ = next(iter(needed.items()))
        raise BagError(f'{plan.path}: topic {cams[name]}: message {missing} was indexed but '
                       f'not found when reading frames (the bag changed while converting?)')
    records = []
    for episode, writer, pix in zip(kept, writers, pixels):
        frames = episode['state'].shape[0]
        if writer.close() != frames:
            raise BagError(f'{plan.path}: episode {episode["report"].episode}: wrote '
                           f'{writer.next} frames, planned {frames}')
        ks = np.arange(frames)
        stats = {'observation.state': compute_stats(episode['state']),
                 'action': compute_stats(episode['action']),
                 **{camera_key(n): image_stats(np.concatenate(p), len(p))
                    for n, p in pix.items()},
                 'timestamp': compute_stats((ks / profile.fps).astype(np.float32)),
                 'frame_index': compute_stats(ks)}
        records.append(EpisodeRecord(
            length=frames, task=plan.task, stats=stats,
            source={'bag': str(plan.path), 'sha256': plan.sha256,
                    'episode_in_bag': episode['report'].episode,
                    'grid_start_ns': int(episode['grid'][0])}))
    return records


def index_bag(path: Path, profile: BagProfile, instruction: str | None) -> BagPlan:
    """Pass 1 and planning for one bag.

    :param instruction: the CLI's, which wins over a sidecar file, the instruction topic and
        the profile's default, in that order.
    """
    sha256 = bag_sha256(path)
    with Bag(path) as bag:
        index = _index_pass(bag, profile)
        task = instruction or _sidecar_instruction(path) or index['instruction'] \
            or profile.instruction
        if not task:
            raise BagError(f'{path}: no instruction: give --instruction, a sidecar '
                           f'{_sidecar_path(path).name}, a message on '
                           f'{profile.instruction_topic}, or instruction in the profile')
        plans = plan_episodes(bag, profile, index)
    return BagPlan(path=path, sha256=sha256, task=task, cams=index['cams'],
                   types=index['types'], plans=plans)


def _sidecar_path(path: Path) -> Path:
    """instruction.txt inside a bag directory, or <bag file>.instruction.txt beside it."""
    return path / 'instruction.txt' if path.is_dir() else path.with_name(
        path.name + '.instruction.txt')


def _sidecar_instruction(path: Path) -> str | None:
    sidecar = _sidecar_path(path)
    return sidecar.read_text().strip() or None if sidecar.is_file() else None
