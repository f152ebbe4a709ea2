# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""gen-demos: the scripted expert drives the real nodes, and a recorder writes rosbag2 MCAP.

Per episode: reset mock_arm_node and sim_scene_node (task, seed, options set as parameters),
publish the instruction, then stream the expert's joint path to the arm controller at 10 Hz (1 s
of trajectory each time, bridged from the controller's desired state, as a teleoperation
client does) and the gripper command when it changes, while recording the cameras (30 Hz),
/joint_states (125 Hz), the gripper command and the instruction, with receive times, exactly
what ``ros2 bag record`` would store. One bag per episode, converted by bag2dataset's default
profile without options.

The recording is in real time, so a stall of this machine shows in the bag as a stream older
than the profile's max_age_s (seen once on a loaded CI runner: bag2dataset kept 139 of 194
frames). Each bag is therefore indexed with that profile right after it is written,
and an episode with a stale or dropped stretch is recorded again, up to RECORD_ATTEMPTS times;
gen_demos.json says how many attempts each took and what was still stale.
"""
from __future__ import annotations

import json
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64MultiArray, String

from remem_vla_ros.bag.episode import index_bag
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.ros.sim_graph import SimGraph, STREAM_HZ
from remem_vla_ros.sim.evaluation import TAIL_S
from remem_vla_ros.sim.tasks import Expert, make_episode
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

RECORDED = {'/wrist_camera/color/image_raw': Image,
            '/third_person_camera/color/image_raw': Image,
            '/joint_states': JointState, '/gripper_controller/commands': Float64MultiArray,
            '/instruction': String}
RECORD_ATTEMPTS = 3
TYPE_NAMES = {Image: 'sensor_msgs/msg/Image', JointState: 'sensor_msgs/msg/JointState',
              Float64MultiArray: 'std_msgs/msg/Float64MultiArray', String: 'std_msgs/msg/String'}


def to_rosbags(msg: Any, typestore) -> Any:
    """An rclpy message as the equivalent rosbags message (recursively, arrays as numpy).

    rclpy's serialize_message returns the rmw buffer with up to 8 bytes of uninitialised
    trailing padding on this build (measured: a JointState of 84 CDR bytes came back as 92),
    which rosbags rightly refuses to read; serialising with rosbags gives the exact CDR.
    """
    kind = typestore.types[_type_name(msg)]
    values = {}
    for name, field_type in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            value = to_rosbags(value, typestore)
        elif field_type.startswith('sequence<') and value and hasattr(
                value[0], 'get_fields_and_field_types'):
            value = [to_rosbags(v, typestore) for v in value]
        elif field_type.startswith(('sequence<', 'double[', 'float[')) or \
                type(value).__name__ in ('array', 'ndarray'):
            if field_type.startswith('sequence<string') or field_type.startswith('string['):
                value = list(value)
            else:
                value = np.asarray(value)
        values[name] = value
    return kind(**values)


def _type_name(msg: Any) -> str:
    module = type(msg).__module__.split('.')[0]
    return f'{module}/msg/{type(msg).__name__}'


class _Recorder:
    """Messages with receive times, written to one MCAP bag at the end."""

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.messages: list[tuple[int, str, bytes]] = []
        self.active = False

    def callback(self, topic: str):
        def on_message(msg: Any) -> None:
            if self.active:
                data = self.typestore.serialize_cdr(to_rosbags(msg, self.typestore),
                                                    _type_name(msg))
                self.messages.append((time.time_ns(), topic, data))
        return on_message

    def write(self, path: Path) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connections = {topic: writer.add_connection(topic, TYPE_NAMES[kind],
                                                        typestore=self.typestore)
                           for topic, kind in RECORDED.items()}
            for stamp, topic, data in sorted(self.messages, key=lambda m: m[0]):
                writer.write(connections[topic], stamp, data)
        self.messages = []


def recording_problems(bag: Path) -> list[str]:
    """What bag2dataset's default profile would cut or drop in ``bag`` (empty: it converts
    whole)."""
    problems = []
    for report in index_bag(bag, load_profile(), None).reports:
        if report.dropped:
            problems.append(f'episode {report.episode} dropped: {report.dropped}')
        elif report.stale:
            problems.append(f'stale at {report.stale} s')
    return problems


def generate(task: str, seeds: Sequence[int], out: Path,
             options: dict[str, Any] | None = None, log_dir: Path | None = None,
             progress: bool = True) -> list[dict[str, Any]]:
    """Record one expert demo per seed into ``out``/episode_NNNN (one MCAP bag each), in order.

    :return: per episode: bag path, seed, success as sim_scene_node judged it, frames, the
        recording attempts and what bag2dataset would still cut (empty when it converts whole).
    """
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    options = options or {}
    kinematics = UR5Kinematics()
    results = []
    with SimGraph(task, log_dir=log_dir) as graph:
        recorder = _Recorder()
        for topic, kind in RECORDED.items():
            graph.node.create_subscription(kind, topic, recorder.callback(topic), 50)
        instruction = graph.node.create_publisher(String, '/instruction', 10)
        for e, episode_seed in enumerate(tqdm(seeds, desc=f'gen-demos {task}',
                                              disable=not progress)):
            episode = make_episode(task, episode_seed, **options)
            bag = out / f'episode_{e:04d}'
            for attempt in range(1, RECORD_ATTEMPTS + 1):
                expert = Expert(episode, kinematics, STREAM_HZ)
                graph.start_episode(options, episode_seed)
                recorder.active = True
                instruction.publish(String(data=episode.instruction))
                final = graph.stream_expert(expert, expert.duration + TAIL_S)
                recorder.active = False
                frames = sum(1 for _, topic, _ in recorder.messages
                             if topic == '/third_person_camera/color/image_raw')
                shutil.rmtree(bag, ignore_errors=True)
                recorder.write(bag)
                (bag / 'instruction.txt').write_text(episode.instruction + '\n')
                problems = recording_problems(bag)
                if not problems:
                    break
            results.append({'bag': str(bag), 'seed': episode_seed,
                            'success': bool(final.get('success')),
                            'cause': final.get('cause', 'no task state'),
                            'camera_frames': frames, 'final_state': final,
                            'duration_s': round(expert.duration + TAIL_S, 2),
                            'attempts': attempt, 'recording_problems': problems})
    (out / 'gen_demos.json').write_text(json.dumps(results, indent=2))
    return results
