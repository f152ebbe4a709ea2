# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""sim_scene_node: the simulated table's cameras and task logic around the mock arm.

- subscribes /joint_states (the mock arm's, gripper joint included) and steps the world's
  rules (grasp, press, push, touch) on every message, by its stamps: at the arm's 125 Hz, as
  fast mode does, and not only at the render rate, where a press shorter than a frame was lost;
- publishes both cameras (sensor_msgs/Image rgb8, 256x256) at ``rate_hz`` on the topics the
  policy node and bag2dataset expect by default, stamped with the /joint_states stamp of the
  arm state they show (a camera's capture time), and ``~/task_state`` (std_msgs/String, JSON:
  task, seed, episode_number (counts resets), instruction, success, object state) at the
  same rate;
- serves ``~/reset`` (std_srvs/Trigger): a new episode of ``task`` with ``seed`` and
  ``task_options`` as they are set now (they can be changed with ``ros2 param set``).
All logic is in sim/scene.py.
"""
from __future__ import annotations

import json
import threading
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from remem_vla_ros.ros.conversions import joints_from_msg, time_to_seconds
from remem_vla_ros.ros.node_main import run_node
from remem_vla_ros.ros.parameters import (
    declare_parameters, ParameterError, parameters_help, ParameterSpec)
from remem_vla_ros.sim.ur5_kinematics import KinematicsError, UR_JOINT_NAMES

NODE_NAME = 'sim_scene_node'
PARAMETERS = (
    ParameterSpec('task', 'spatial', 'memory task of the next episode: spatial, temporal, '
                  'episodic, visual, sequential or long_horizon',
                  read_only=False),
    ParameterSpec('seed', 0, 'seed of the next episode', min_value=0, max_value=2**31 - 1,
                  read_only=False),
    ParameterSpec('task_options', [''], 'task parameters as key=value, e.g. start_pad=left',
                  read_only=False),
    ParameterSpec('rate_hz', 30.0, 'camera and task-state rate, Hz', min_value=1.0,
                  max_value=120.0),
    ParameterSpec('cameras.wrist_topic', '/wrist_camera/color/image_raw', 'wrist camera topic'),
    ParameterSpec('cameras.third_person_topic', '/third_person_camera/color/image_raw',
                  'third-person camera topic'),
    ParameterSpec('joint_states_topic', '/joint_states', 'the arm\'s JointState topic'),
    ParameterSpec('gripper.joint_name', 'robotiq_85_left_knuckle_joint',
                  'gripper joint in joint_states'),
    ParameterSpec('gripper.closed_threshold_rad', 0.4, 'finger joint above this is closed',
                  min_value=0.0, max_value=10.0),
    ParameterSpec('urdf_path', '', 'UR5 URDF; empty = example-robot-data'),
)
HELP = f'''usage: ros2 run remem_vla_ros {NODE_NAME} [--ros-args -p N:=V ...]

The simulated memory-task table: renders the wrist and third-person cameras from the arm's
joint states, runs the task logic, reports success on ~/task_state. ~/reset starts an episode.

{parameters_help(NODE_NAME, PARAMETERS)}'''


def parse_options(items: list[str]) -> dict[str, Any]:
    """['start_pad=left', 'count=3'] -> {'start_pad': 'left', 'count': 3}."""
    options: dict[str, Any] = {}
    for item in items:
        if not item:
            continue
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise ParameterError(f"parameter 'task_options': {item!r} is not key=value")
        options[key] = int(value) if value.lstrip('-').isdigit() else value
    return options


class SimSceneNode(Node):

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        from remem_vla_ros.sim.scene import Scene
        from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
        values = declare_parameters(self, PARAMETERS)
        self.values = values
        self.lock = threading.Lock()
        self.scene = Scene(UR5Kinematics(values['urdf_path'] or None), values['task'],
                           values['seed'], parse_options(values['task_options']),
                           values['gripper.closed_threshold_rad'])
        self.last_stamp: float | None = None       # of the /joint_states the world last saw
        self.shown_stamp = None                    # that message's stamp (builtin Time)
        # Reliable, as realsense2_camera publishes: compatible with best-effort subscribers
        # (policy_node's sensor-data QoS) and reliable ones (ros2 bag record, tools).
        self.publishers_ = {
            'wrist': self.create_publisher(Image, values['cameras.wrist_topic'], 5),
            'third_person': self.create_publisher(Image, values['cameras.third_person_topic'],
                                                  5)}
        self.state_pub = self.create_publisher(String, '~/task_state', 10)
        # Deep enough for a render's worth of 125 Hz joint states: each one is a world step.
        self.create_subscription(JointState, values['joint_states_topic'], self._on_joints, 50)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_timer(1.0 / values['rate_hz'], self._on_timer)
        self.get_logger().info(f'{NODE_NAME}: task {values["task"]}, seed {values["seed"]}, '
                               f'{values["rate_hz"]:g} Hz')

    def _on_joints(self, msg: JointState) -> None:
        joints = joints_from_msg(msg, UR_JOINT_NAMES, self.values['gripper.joint_name'])
        if joints is None:
            return
        stamp = time_to_seconds(msg.header.stamp)
        # The world's clock runs on the arm's stamps; one out of order does not run it back.
        dt = 0.0 if self.last_stamp is None else max(stamp - self.last_stamp, 0.0)
        with self.lock:
            self.scene.update(*joints, dt)
            if self.last_stamp is None or stamp >= self.last_stamp:
                self.shown_stamp = msg.header.stamp
        self.last_stamp = max(stamp, self.last_stamp or stamp)

    def _on_timer(self) -> None:
        with self.lock:
            frames = self.scene.frames()
            state = self.scene.state()
            shown = self.shown_stamp
        # A camera stamps its frame at capture: the time of what it shows. Here that is the
        # arm's state the world last stepped to, which trails the render when joint states
        # queue up behind a busy executor.
        stamp = shown if shown is not None else self.get_clock().now().to_msg()
        for name, rgb in frames.items():
            msg = Image(height=rgb.shape[0], width=rgb.shape[1], encoding='rgb8',
                        is_bigendian=0, step=rgb.shape[1] * 3, data=rgb.tobytes())
            msg.header.stamp = stamp
            msg.header.frame_id = f'{name}_camera'
            self.publishers_[name].publish(msg)
        self.state_pub.publish(String(data=json.dumps(state)))

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        task = self.get_parameter('task').value
        seed = self.get_parameter('seed').value
        try:
            options = parse_options(list(self.get_parameter('task_options').value))
            with self.lock:
                self.scene.reset(task, seed, options)
        except (ParameterError, ValueError) as error:
            response.success = False
            response.message = str(error)
            return response
        response.success = True
        response.message = f'{task} seed {seed}: {self.scene.episode.instruction}'
        self.get_logger().info(response.message)
        return response


def main(argv: list[str] | None = None) -> int:
    return run_node(NODE_NAME, SimSceneNode, (ParameterError, KinematicsError, ValueError),
                    argv)
