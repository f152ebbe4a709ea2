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
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.ros.conversions import trajectory_msg_from_command
from remem_vla_ros.ros.graph import (call_service, private_node, spin_until, wait_for_service,
                                     wait_for_subscribers)
from remem_vla_ros.ros.processes import NodeProcess, isolate_ros_graph
from remem_vla_ros.sim.tasks import Expert, expert_command, make_episode
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

RECORDED = {'/wrist_camera/color/image_raw': Image,
            '/third_person_camera/color/image_raw': Image,
            '/joint_states': JointState, '/gripper_controller/commands': Float64MultiArray,
            '/instruction': String}
TYPE_NAMES = {Image: 'sensor_msgs/msg/Image', JointState: 'sensor_msgs/msg/JointState',
              Float64MultiArray: 'std_msgs/msg/Float64MultiArray', String: 'std_msgs/msg/String'}
STREAM_HZ = 10.0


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


def _set_parameters(executor, client, values: dict[str, Any]) -> None:
    request = SetParameters.Request()
    for name, value in values.items():
        if isinstance(value, int):
            v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        elif isinstance(value, list):
            v = ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY,
                               string_array_value=value)
        else:
            v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(value))
        request.parameters.append(ParameterMsg(name=name, value=v))
    result = call_service(executor, client, request)
    failed = [r.reason for r in result.results if not r.successful]
    if failed:
        raise RuntimeError(f'sim_scene_node refused parameters: {failed}')


def generate(task: str, episodes: int, out: Path, seed: int = 0,
             options: dict[str, Any] | None = None, log_dir: Path | None = None,
             progress: bool = True) -> list[dict[str, Any]]:
    """Record ``episodes`` expert demos into ``out``/episode_NNNN (one MCAP bag each).

    :return: per episode: bag path, seed, success as sim_scene_node judged it, frames.
    """
    from tqdm import tqdm

    isolate_ros_graph()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    options = options or {}
    kinematics = UR5Kinematics()
    arm = NodeProcess('mock_arm_node', [], log_dir=log_dir)
    scene = NodeProcess('sim_scene_node', ['--ros-args', '-p', f'task:={task}', '-p',
                                           f'seed:={seed}'], log_dir=log_dir)
    results = []
    try:
        with private_node('gen_demos') as (node, executor):
            recorder = _Recorder()
            for topic, kind in RECORDED.items():
                node.create_subscription(kind, topic, recorder.callback(topic), 50)
            states: list[dict] = []
            node.create_subscription(String, '/sim_scene_node/task_state',
                                     lambda m: states.append(json.loads(m.data)), 10)
            trajectory = node.create_publisher(
                JointTrajectory, '/scaled_joint_trajectory_controller/joint_trajectory', 10)
            gripper = node.create_publisher(Float64MultiArray, '/gripper_controller/commands',
                                            10)
            instruction = node.create_publisher(String, '/instruction', 10)
            arm_reset = node.create_client(Trigger, '/mock_arm_node/reset')
            scene_reset = node.create_client(Trigger, '/sim_scene_node/reset')
            scene_params = node.create_client(SetParameters, '/sim_scene_node/set_parameters')
            for client in (arm_reset, scene_reset, scene_params):
                wait_for_service(executor, client, 60)
            wait_for_subscribers(executor, trajectory, 60)
            wait_for_subscribers(executor, gripper, 60)
            for e in tqdm(range(episodes), desc=f'gen-demos {task}', disable=not progress):
                episode_seed = seed + e
                episode = make_episode(task, episode_seed, **options)
                expert = Expert(episode, kinematics, STREAM_HZ)
                _set_parameters(executor, scene_params, {
                    'seed': episode_seed, 'task': task,
                    'task_options': [f'{k}={v}' for k, v in options.items()] or ['']})
                call_service(executor, arm_reset, Trigger.Request())
                gripper.publish(Float64MultiArray(data=[0.0]))
                call_service(executor, scene_reset, Trigger.Request())
                states.clear()
                spin_until(executor, lambda: bool(states), 10, 'task state after reset')
                recorder.active = True
                instruction.publish(String(data=episode.instruction))
                start = time.monotonic()
                closed = False
                next_send = start
                end = start + expert.duration + 1.0
                while time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.005)
                    now = time.monotonic()
                    if now >= next_send:
                        command, want = expert_command(expert, now - start, hz=STREAM_HZ)
                        trajectory.publish(trajectory_msg_from_command(command))
                        if want != closed:
                            gripper.publish(Float64MultiArray(data=[1.0 if want else 0.0]))
                            closed = want
                        next_send += 1.0 / STREAM_HZ
                recorder.active = False
                final = states[-1] if states else {}
                bag = out / f'episode_{e:04d}'
                frames = sum(1 for _, topic, _ in recorder.messages
                             if topic == '/third_person_camera/color/image_raw')
                recorder.write(bag)
                (bag / 'instruction.txt').write_text(episode.instruction + '\n')
                results.append({'bag': str(bag), 'seed': episode_seed,
                                'success': bool(final.get('success')), 'camera_frames': frames,
                                'final_state': final,
                                'duration_s': round(expert.duration + 1.0, 2)})
    finally:
        scene.stop()
        arm.stop()
    (out / 'gen_demos.json').write_text(json.dumps(results, indent=2))
    return results
