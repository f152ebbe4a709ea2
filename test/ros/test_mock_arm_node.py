# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""mock_arm_node as a process, driven from this process over DDS like a real UR5."""
from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.ros.conversions import trajectory_msg_from_command
from remem_vla_ros.ros.graph import call_service, wait_for_service, wait_for_subscribers
from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES, UR5Kinematics

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
RATE_HZ = 125.0
MAX_VELOCITY = np.array([3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
# The arm tracks the commanded line within this (the servo lag is 2 cycles at <= 0.3 rad/s).
TRACKING_TOLERANCE_RAD = 0.01
MAX_LAG_S = 0.05          # how much the servo lag may vary: a few late control cycles


class ArmClient:
    """What a UR5 client has: trajectory and gripper publishers, /joint_states, reset."""

    def __init__(self, ros):
        self.ros = ros
        node = ros.node
        self.states: list[tuple[float, np.ndarray]] = []
        self.counters: dict[str, str] = {}
        node.create_subscription(JointState, '/joint_states', self._on_state, 100)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.trajectory = node.create_publisher(
            JointTrajectory, '/scaled_joint_trajectory_controller/joint_trajectory',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.gripper = node.create_publisher(Float64MultiArray, '/gripper_controller/commands', 10)
        self.reset_client = node.create_client(Trigger, '/mock_arm_node/reset')
        ros.spin_until(lambda: len(self.states) > 0, what='the first /joint_states')
        wait_for_subscribers(ros.executor, self.trajectory)
        wait_for_subscribers(ros.executor, self.gripper)
        wait_for_service(ros.executor, self.reset_client)

    def _on_state(self, msg: JointState) -> None:
        self.names = list(msg.name)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.states.append((stamp, np.array(msg.position)))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith('mock_arm_node'):
                self.counters = {kv.key: kv.value for kv in status.values}

    @property
    def arm(self) -> np.ndarray:
        return self.states[-1][1][:6]

    def send(self, points, names=UR_JOINT_NAMES, stamp=0.0) -> None:
        self.trajectory.publish(trajectory_msg_from_command(
            TrajectoryCommand(list(names), list(points), stamp)))

    def wait_counter(self, key: str, value: int, timeout_s: float = 10.0) -> None:
        self.ros.spin_until(lambda: int(self.counters.get(key, -1)) >= value, timeout_s,
                            f'diagnostics {key} >= {value}')

    def wait_still_at(self, target, timeout_s: float = 10.0) -> None:
        self.ros.spin_until(lambda: np.allclose(self.arm, target, atol=1e-6), timeout_s,
                            f'the arm at {np.round(target, 4)}')


@pytest.fixture
def client(ros, launch):
    launch('mock_arm_node', '--ros-args', '-p', f'control.rate_hz:={RATE_HZ}',
           '-p', 'diagnostics.period_s:=0.2')
    return ArmClient(ros)


def line_to(offset: float, duration: float) -> list[TrajectoryPoint]:
    return [TrajectoryPoint(duration, list(HOME + offset))]


def test_joint_states_carry_all_joints_at_the_configured_rate(ros, client):
    ros.spin_for(1.0)
    assert client.names == [*UR_JOINT_NAMES, 'robotiq_85_left_knuckle_joint']
    stamps = np.array([s for s, _ in client.states[-100:]])
    periods = np.diff(stamps)
    assert np.all(periods > 0)
    assert np.median(periods) == pytest.approx(1.0 / RATE_HZ, rel=0.1)
    np.testing.assert_allclose(client.arm, HOME)


def test_tool0_pose_is_the_fk_of_the_reported_joints(ros, client):
    poses = {}

    def on_pose(msg: PoseStamped) -> None:
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        p, o = msg.pose.position, msg.pose.orientation
        poses[stamp] = (msg.header.frame_id, np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w]))

    ros.node.create_subscription(PoseStamped, '/mock_arm_node/tool0_pose', on_pose, 100)
    client.send(line_to(0.3, 1.0))
    client.wait_still_at(HOME + 0.3)
    ros.spin_for(0.2)
    kinematics = UR5Kinematics()
    matched = 0
    for stamp, q in client.states:
        if stamp in poses:
            frame, pose = poses[stamp]
            position, orientation = kinematics.tool0_pose(q[:6])
            assert frame == 'base_link'
            np.testing.assert_allclose(pose, np.concatenate([position, orientation]), atol=1e-9)
            matched += 1
    assert matched > 50


def test_a_trajectory_from_another_process_is_tracked(ros, client):
    client.send(line_to(0.3, 1.0))
    client.wait_still_at(HOME + 0.3)
    moving = [(t, q[:6]) for t, q in client.states if not np.allclose(q[:6], HOME)]
    # The reference is the straight line the trajectory commands, 0.3 rad in 1 s: every
    # sample is on it, and on its schedule. Where the arm is on the line says when the
    # command had it there; that time trails the sample's stamp by the servo lag, two control
    # cycles (16 ms), which a late cycle on a loaded machine stretches (a fixed 0.01 rad bound
    # from the first moving sample, 33 ms at 0.3 rad/s, failed CI once at 0.0104).
    trails = []
    for t, q in moving:
        progress = (q - HOME) / 0.3                       # 0 -> 1 along the line, per joint
        assert np.ptp(progress) * 0.3 < TRACKING_TOLERANCE_RAD
        if progress.mean() < 0.95:
            trails.append(t - float(progress.mean()) * 1.0)
    assert len(trails) > 50 and np.ptp(trails) < MAX_LAG_S
    assert int(client.counters.get('limit_violations', 0)) == 0


def test_replacement_mid_motion_does_not_jump(ros, client):
    client.send(line_to(0.5, 2.0))
    ros.spin_until(lambda: client.arm[0] > 0.1, what='the arm halfway')
    client.send(line_to(-0.2, 1.5))
    client.wait_still_at(HOME - 0.2)
    stamps = np.array([t for t, _ in client.states])
    arm = np.array([q[:6] for _, q in client.states])
    speeds = np.abs(np.diff(arm, axis=0)) / np.diff(stamps)[:, None]
    assert np.all(speeds <= MAX_VELOCITY * 1.05)
    client.wait_counter('accepted', 2)


def bad_messages():
    """Every way a client can get a trajectory wrong, as JTC (and we) refuse it."""
    good = HOME + 0.2
    p = lambda t, q=good, **kw: TrajectoryPoint(t, list(q), **kw)  # noqa: E731
    short = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
             'wrist_2_joint')
    return [
        ('joint_names', dict(points=[p(1.0)], names=short)),
        ('joint_names', dict(points=[p(1.0)], names=[*short, 'gripper'])),
        ('empty', dict(points=[])),
        ('vector_size', dict(points=[TrajectoryPoint(1.0, list(good[:5]))])),
        ('vector_size', dict(points=[p(1.0, velocities=[0.0] * 3)])),
        ('vector_size', dict(points=[p(1.0, effort=[1.0] * 6)])),
        ('not_finite', dict(points=[TrajectoryPoint(1.0, [math.nan, *good[1:]])])),
        ('not_finite', dict(points=[TrajectoryPoint(1.0, [math.inf, *good[1:]])])),
        ('time_not_increasing', dict(points=[p(1.0), p(1.0)])),
        ('time_not_increasing', dict(points=[p(1.0), p(0.5)])),
        ('final_velocity', dict(points=[p(1.0, velocities=[0.1] * 6)])),
        ('ends_in_past', dict(points=[p(1.0)], stamp=1000.0)),
        ('position_limit', dict(points=[TrajectoryPoint(5.0, [0, -1.5708, 3.5, 0, 0, 0])])),
        ('velocity_limit', dict(points=[p(0.01)])),
    ]


def test_every_invalid_trajectory_is_rejected_while_the_arm_holds(ros, client):
    messages = bad_messages()
    for i, (_, kwargs) in enumerate(messages):
        client.send(**kwargs)
        client.wait_counter('rejected_total', i + 1)
    start = len(client.states)
    ros.spin_for(0.5)
    held = np.array([q[:6] for _, q in client.states[start - 50:]])
    np.testing.assert_array_equal(held, np.tile(HOME, (len(held), 1)))
    expected: dict[str, int] = {}
    for reason, _ in messages:
        expected[reason] = expected.get(reason, 0) + 1
    for reason, count in expected.items():
        assert int(client.counters[f'rejected.{reason}']) == count, reason
    assert int(client.counters['accepted']) == 0


def test_stamped_trajectory_starts_at_its_stamp(ros, client):
    now = ros.node.get_clock().now().nanoseconds * 1e-9
    client.send(line_to(0.1, 0.5), stamp=now + 1.0)
    client.wait_still_at(HOME + 0.1)
    arrival = next(t for t, q in client.states if np.allclose(q[:6], HOME + 0.1, atol=1e-6))
    # Arrives at stamp + time_from_start, plus the 2-cycle servo lag.
    assert arrival - (now + 1.5) == pytest.approx(2 / RATE_HZ, abs=0.03)


def test_reset_returns_home(ros, client):
    client.send(line_to(0.3, 1.0))
    client.wait_still_at(HOME + 0.3)
    response = call_service(ros.executor, client.reset_client, Trigger.Request())
    assert response.success
    client.wait_still_at(HOME)


def test_gripper_closes_in_its_closing_time_and_refuses_bad_commands(ros, client):
    client.gripper.publish(Float64MultiArray(data=[1.0]))
    ros.spin_until(lambda: client.states[-1][1][6] >= 0.7929 - 1e-9, what='gripper closed')
    stamps = [t for t, q in client.states if 0 < q[6] < 0.7929 - 1e-9]
    assert stamps[-1] - stamps[0] == pytest.approx(0.6, abs=0.05)
    for bad in ([2.0], [math.nan], [0.1, 0.2]):
        client.gripper.publish(Float64MultiArray(data=bad))
    client.wait_counter('gripper_rejected', 3)
    assert client.states[-1][1][6] == pytest.approx(0.7929)


@pytest.mark.parametrize('argument,message', [
    ('control.rate_hz:=5000.0', "'control.rate_hz' is outside its range"),
    ('control.rate_hz:=500', "'control.rate_hz' must be of type double"),
    ('home_positions_rad:=[0.0,1.0]', "'home_positions_rad' needs 6 values"),
    ('home_positions_rad:=[0.0,0.0,4.0,0.0,0.0,0.0]', "'home_positions_rad'"),
    ('urdf_path:=/nonexistent.urdf', 'URDF not found'),
])
def test_an_invalid_parameter_stops_the_node_naming_it(launch, argument, message):
    process = launch('mock_arm_node', '--ros-args', '-p', argument)
    assert process.process.wait(timeout=30) == 2
    assert message in process.log()
