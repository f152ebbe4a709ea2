# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Expert demos recorded on the simulated clock: the same bag gen-demos records through the
real nodes, faster than real time.

The expert streams 1 s trajectories at 10 Hz into the mock arm's JTC emulation (125 Hz), exactly
as in fast-mode evaluation; every control step's joint state goes into the bag as
/joint_states (125 Hz), and both cameras are rendered at 30 Hz, stamped at capture and
received 30 ms later, as JPEG CompressedImage (quality 95, what bag2dataset stores, so it
passes them through without re-encoding; raw 256x256 frames at 30 Hz would take 2 GB per
long-horizon demo). The instruction goes on /instruction. bag2dataset converts the bags with
its default profile.

A takeover demo (``takeover``, sim/takeover.py) records the same topics while a checkpoint
drives until the expert takes over: the policy's own history, then the expert's answer. It also
records who drove on /intervention (std_msgs/Bool, False from the start, True at the takeover,
as an HG-DAgger teleoperation rig records it), which bag2dataset turns into the
is_expert_action column: training learns the expert's actions alone, from the policy's history.

``image_format='png'`` records lossless PNG CompressedImage instead (about 6 times the bytes),
for ``bag2dataset --image-format png``: then the dataset's frames are the renders closed-loop
evaluation reads, bit for bit. JPEG's artefacts are a fraction of a grey level, but the
simulator repeats its start frames exactly, and a policy can fit them (BENCHMARKS.md, "tenth
attempt").
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from remem_vla_ros.bag.profile import DEFAULT_IMAGE_FORMAT, IMAGE_FORMATS
from remem_vla_ros.data.image_codec import encode
from remem_vla_ros.sim.evaluation import Outcome, run_episode
from remem_vla_ros.sim.perturbation import ATTEMPTS, Perturbation, Perturbations
from remem_vla_ros.sim.takeover import Takeover
from remem_vla_ros.sim.tasks import make_episode
from remem_vla_ros.sim.trajectory_controller import TrajectoryRejected
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics, UR_JOINT_NAMES

CAMERA_HZ = 30.0
CAMERA_LATENCY_S = 0.03
JPEG_QUALITY = 95
CAMERA_TOPICS = {'wrist': '/wrist_camera/color/image_raw',
                 'third_person': '/third_person_camera/color/image_raw'}
GRIPPER_JOINT = 'robotiq_85_left_knuckle_joint'
INTERVENTION_TOPIC = '/intervention'     # bag2dataset's default profile reads it
START_NS = 1_700_000_000_000_000_000


class _BagEvents:
    """What a recorder would have received, as (receive ns, topic, msgtype, message)."""

    def __init__(self, typestore, image_format: str = DEFAULT_IMAGE_FORMAT) -> None:
        self.types = typestore.types
        self.image_format = image_format
        self.events: list[tuple[int, str, str, Any]] = []
        self.next_frame = 0
        self.last_t = 0.0              # simulated seconds recorded so far

    def _header(self, ns: int):
        return self.types['std_msgs/msg/Header'](stamp=self.types['builtin_interfaces/msg/Time'](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id='')

    def intervention(self, t: float, expert: bool) -> None:
        """Who drives from ``t`` on: the expert (True) or the policy."""
        self.events.append((START_NS + int(round(t * 1e9)), INTERVENTION_TOPIC,
                            'std_msgs/msg/Bool', self.types['std_msgs/msg/Bool'](data=expert)))

    def __call__(self, t: float, state, scene) -> None:
        self.last_t = t
        ns = START_NS + int(round(t * 1e9))
        self.events.append((ns + 1_000_000, '/joint_states', 'sensor_msgs/msg/JointState',
                            self.types['sensor_msgs/msg/JointState'](
                                header=self._header(ns), name=[*UR_JOINT_NAMES, GRIPPER_JOINT],
                                position=np.asarray(state.positions, dtype=np.float64),
                                velocity=np.zeros(7), effort=np.zeros(7))))
        if t + 1e-9 >= self.next_frame / CAMERA_HZ:
            self.next_frame += 1
            receive = ns + int(CAMERA_LATENCY_S * 1e9)
            for name, rgb in scene.frames().items():
                data = encode(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), self.image_format,
                              JPEG_QUALITY)
                self.events.append((receive, CAMERA_TOPICS[name],
                                    'sensor_msgs/msg/CompressedImage',
                                    self.types['sensor_msgs/msg/CompressedImage'](
                                        header=self._header(ns), format=self.image_format,
                                        data=np.frombuffer(data, np.uint8))))


def record_demo(task: str, seed: int, path: Path, options: dict[str, Any] | None = None,
                kinematics: UR5Kinematics | None = None,
                perturbation: Perturbation | None = None,
                image_format: str = DEFAULT_IMAGE_FORMAT,
                takeover: TakeoverSource | None = None) -> dict[str, Any]:
    """One expert episode as an MCAP bag at ``path``. :return: its summary (success, cause).

    :param perturbation: knock the expert off its path (sim/perturbation.py). That can make
        it miss a grasp, so a failed perturbed episode is played again with other draws
        (the same task instance), up to perturbation.ATTEMPTS times; the bag holds the last
        attempt.
    :param image_format: the cameras' CompressedImage format, 'jpeg' (q95) or 'png' (lossless).
    :param takeover: a takeover demo (sim/takeover.py): the checkpoint drives until the expert
        takes over. One attempt; an episode that fails (the policy never got to the takeover,
        or the expert could not finish from there) writes no bag, and its summary's ``bag`` is
        None: it would teach the failure.
    """
    from rosbags.typesys import Stores, get_typestore

    if takeover is not None and perturbation is not None:
        raise ValueError('a takeover demo is not perturbed: the policy drives it off the '
                         "expert's path already")
    if image_format not in IMAGE_FORMATS:
        raise ValueError(f'image_format must be one of {IMAGE_FORMATS}, got {image_format!r}')
    typestore = get_typestore(Stores.ROS2_JAZZY)
    instruction = make_episode(task, seed, **(options or {})).instruction
    if takeover is not None:
        return _record_takeover(task, seed, path, options, kinematics, image_format, takeover,
                                typestore, instruction)
    for attempt in range(ATTEMPTS if perturbation is not None else 1):
        events = _BagEvents(typestore, image_format)
        events.events.append((START_NS, '/instruction', 'std_msgs/msg/String',
                              typestore.types['std_msgs/msg/String'](data=instruction)))
        perturbations = None if perturbation is None else Perturbations(
            perturbation, np.random.default_rng([seed, attempt, 2]))
        try:
            outcome = run_episode(task, seed, 'expert', options, kinematics=kinematics,
                                  observer=events, perturbations=perturbations)
        except TrajectoryRejected as error:
            if perturbations is None:
                raise
            # Perturbations too fast for the arm: a real UR would protective-stop. Redraw.
            outcome = Outcome(seed, False, f'a perturbed command was rejected: {error}',
                              events.last_t, {})
        if outcome.success:
            break
    _write_bag(path, events, typestore, instruction)
    summary = {'bag': str(path), 'task': task, 'seed': seed, 'success': outcome.success,
               'cause': outcome.cause, 'camera_frames': events.next_frame,
               'duration_s': round(outcome.duration_s, 2)}
    if perturbations is not None:
        summary.update(attempts=attempt + 1, perturbations=len(perturbations.times))
    return summary


def _write_bag(path: Path, events: _BagEvents, typestore, instruction: str) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for receive, topic, msgtype, msg in sorted(events.events, key=lambda e: e[0]):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=typestore)
            writer.write(connections[topic], receive, typestore.serialize_cdr(msg, msgtype))
    (path / 'instruction.txt').write_text(instruction + '\n')


@dataclass(frozen=True)
class TakeoverSource:
    """Who drives a takeover demo before the expert: a PolicyRunner, with its control settings
    (run_episode's), and when the expert takes over."""

    runner: Any
    takeover: Takeover = Takeover()
    execute_ticks: int | None = None


def _record_takeover(task, seed, path, options, kinematics, image_format,
                     source: TakeoverSource, typestore, instruction) -> dict[str, Any]:
    events = _BagEvents(typestore, image_format)
    events.events.append((START_NS, '/instruction', 'std_msgs/msg/String',
                          typestore.types['std_msgs/msg/String'](data=instruction)))
    events.intervention(0.0, False)
    outcome = run_episode(task, seed, 'takeover', options, source.runner, kinematics,
                          observer=events, execute_ticks=source.execute_ticks,
                          takeover=source.takeover)
    if outcome.taken_over_s is not None:
        events.intervention(outcome.taken_over_s, True)
    summary = {'bag': None, 'task': task, 'seed': seed, 'success': outcome.success,
               'cause': outcome.cause or ('' if outcome.taken_over_s is not None else
                                          'the policy never got to the takeover'),
               'camera_frames': events.next_frame, 'duration_s': round(outcome.duration_s, 2),
               'taken_over_s': None if outcome.taken_over_s is None else
               round(outcome.taken_over_s, 2)}
    if outcome.success and outcome.taken_over_s is not None:
        _write_bag(path, events, typestore, instruction)
        summary['bag'] = str(path)
    return summary


def record_demos(task: str, seeds: Sequence[int], out: Path,
                 options: dict[str, Any] | None = None, progress: bool = True,
                 perturbation: Perturbation | None = None,
                 image_format: str = DEFAULT_IMAGE_FORMAT,
                 takeover: TakeoverSource | None = None) -> list[dict[str, Any]]:
    """One demo per seed into ``out``/episode_NNNN, in order; a summary in
    ``out``/gen_demos.json (the same shape as gen-demos'). ``perturbation``: perturbed demos;
    ``image_format``, ``takeover``: as in record_demo (a failed takeover leaves its
    episode_NNNN out)."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kinematics = UR5Kinematics()
    results = [record_demo(task, seed, out / f'episode_{e:04d}', options, kinematics,
                           perturbation, image_format, takeover)
               for e, seed in enumerate(tqdm(seeds, desc=f'gen-demos {task} (fast)',
                                             disable=not progress))]
    (out / 'gen_demos.json').write_text(json.dumps(results, indent=2))
    return results
