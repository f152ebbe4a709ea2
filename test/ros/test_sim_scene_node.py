# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""sim_scene_node with mock_arm_node: cameras at their rate, the arm visible, task state, reset."""
import json

import numpy as np
from sensor_msgs.msg import Image
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from sensor_msgs.msg import JointState

from remem_vla_ros.ros.conversions import trajectory_msg_from_command
from remem_vla_ros.ros.graph import call_service, wait_for_service, wait_for_subscribers
from remem_vla_ros.sim.tasks.spatial import BUTTON_XY
from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics, UR_JOINT_NAMES
from remem_vla_ros.sim.world import tool_position_for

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
    assert {s['episode_number'] for s in states} == {0}
    response = call_service(ros.executor, reset, Trigger.Request())
    assert response.success and 'put the block back' in response.message
    # Each reset is a new episode_number, so a late state of the old one can be told apart.
    ros.spin_until(lambda: states[-1]['episode_number'] == 1, 30, 'the new episode\'s state')
    assert states[-1]['time_s'] < 1.0


def test_a_press_shorter_than_a_camera_frame_counts(ros, launch):
    """The world's rules run on every /joint_states message (the arm's 125 Hz, as in fast
    mode), not at the render rate: one 8 ms dip of the tip onto the button, between two
    renders a second apart, is a press."""
    launch('sim_scene_node', '--ros-args', '-p', 'rate_hz:=1.0')
    kinematics = UR5Kinematics()
    rotation, _ = kinematics.tool0_transform(HOME)                  # tool pointing down
    down = kinematics.inverse(tool_position_for(np.array([*BUTTON_XY, 0.01]), rotation),
                              rotation, HOME)
    states = []
    ros.node.create_subscription(String, '/sim_scene_node/task_state',
                                 lambda m: states.append(json.loads(m.data)), 10)
    joints = ros.node.create_publisher(JointState, '/joint_states', 50)
    wait_for_subscribers(ros.executor, joints)
    ros.spin_until(lambda: states, 30, 'task state')
    now = ros.node.get_clock().now().nanoseconds
    for k, q in enumerate((HOME, HOME, down, HOME, HOME)):
        msg = JointState(name=[*UR_JOINT_NAMES, 'robotiq_85_left_knuckle_joint'],
                         position=[*map(float, q), 0.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now + k * 8_000_000,
                                                                1_000_000_000)
        joints.publish(msg)
    count = len(states)
    ros.spin_until(lambda: len(states) > count + 1, 30, 'task state after the dip')
    assert states[-1]['buttons'] == {'button': 1}
    # The world's clock ran on the messages' stamps: 4 steps of 8 ms.
    assert abs(states[-1]['time_s'] - states[count - 1]['time_s'] - 0.032) < 1e-3


def test_a_bad_task_option_stops_the_node(launch):
    process = launch('sim_scene_node', '--ros-args', '-p', 'task_options:=[start_pad]')
    assert process.process.wait(timeout=60) == 2
    assert 'not key=value' in process.log()
