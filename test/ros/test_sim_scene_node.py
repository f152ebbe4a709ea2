# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""sim_scene_node with mock_arm_node: cameras at their rate, the arm visible, task state, reset."""
import json

import numpy as np
from sensor_msgs.msg import Image
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.ros.conversions import trajectory_msg_from_command
from remem_vla_ros.ros.graph import call_service, wait_for_service, wait_for_subscribers
from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])


def test_cameras_follow_the_arm_and_reset_starts_an_episode(ros, launch):
    launch('mock_arm_node')
    launch('sim_scene_node', '--ros-args', '-p', 'task_options:=[start_pad=left]')
    frames = {'wrist': [], 'third_person': []}
    for name, topic in (('wrist', '/wrist_camera/color/image_raw'),
                        ('third_person', '/third_person_camera/color/image_raw')):
        ros.node.create_subscription(
            Image, topic, lambda m, n=name: frames[n].append(
                (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                 np.frombuffer(bytes(m.data), np.uint8).reshape(m.height, m.width, 3))), 10)
    states = []
    ros.node.create_subscription(String, '/sim_scene_node/task_state',
                                 lambda m: states.append(json.loads(m.data)), 10)
    ros.spin_until(lambda: len(frames['third_person']) > 30 and states, 60, 'camera frames')
    stamps = np.array([s for s, _ in frames['third_person'][-30:]])
    assert 0.02 < np.median(np.diff(stamps)) < 0.05            # about 30 Hz
    assert frames['wrist'][-1][1].shape == (256, 256, 3)
    assert states[-1]['task'] == 'spatial' and states[-1]['info']['start_pad'] == 'left'
    assert states[-1]['success'] is False
    before = frames['third_person'][-1][1]
    # Move the arm through the mock UR controller: the third-person view changes with it.
    arm = ros.node.create_publisher(JointTrajectory,
                                    '/scaled_joint_trajectory_controller/joint_trajectory', 10)
    wait_for_subscribers(ros.executor, arm)
    arm.publish(trajectory_msg_from_command(TrajectoryCommand(
        list(UR_JOINT_NAMES), [TrajectoryPoint(1.0, list(HOME + [0.4, 0.2, -0.2, 0, 0, 0]))])))
    count = len(frames['third_person'])
    ros.spin_until(lambda: len(frames['third_person']) > count + 45, 30, 'frames while moving')
    assert np.abs(frames['third_person'][-1][1].astype(int) - before).sum() > 1000
    reset = ros.node.create_client(Trigger, '/sim_scene_node/reset')
    wait_for_service(ros.executor, reset)
    response = call_service(ros.executor, reset, Trigger.Request())
    assert response.success and 'put the block back' in response.message


def test_a_bad_task_option_stops_the_node(launch):
    process = launch('sim_scene_node', '--ros-args', '-p', 'task_options:=[start_pad]')
    assert process.process.wait(timeout=60) == 2
    assert 'not key=value' in process.log()
