# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""mock_arm_node: a Pinocchio UR5 driven like the UR scaled_joint_trajectory_controller.

Interface (what the real UR driver offers on Jazzy, plus a gripper):
- subscribes ``/scaled_joint_trajectory_controller/joint_trajectory`` (JointTrajectory, RELIABLE)
  and ``/gripper_controller/commands`` (Float64MultiArray, one value: 0 open, 1 closed);
- publishes ``/joint_states`` (six arm joints + the gripper joint) at ``control.rate_hz``,
  ``~/tool0_pose`` (PoseStamped in base_link) at the same rate, ``/diagnostics`` with counters;
- serves ``~/reset`` (std_srvs/Trigger): back to ``home_positions_rad``, gripper open.
The controller loop runs in its own thread on a fixed absolute schedule, like ros2_control's
update loop; subscriptions and the service run in the executor. All logic is in sim/mock_arm.py.
"""
from __future__ import annotations

from collections import deque
import math
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.ros.conversions import (
    joint_state_msg, tool0_pose_msg, trajectory_command_from_msg)
from remem_vla_ros.ros.node_main import run_node
from remem_vla_ros.ros.parameters import (
    declare_parameters, ParameterError, parameters_help, ParameterSpec)
from remem_vla_ros.sim.gripper import GripperCommandRejected, GripperConfig
from remem_vla_ros.sim.mock_arm import DEFAULT_HOME_RAD, MockArm, MockArmConfig
from remem_vla_ros.sim.trajectory_controller import TrajectoryRejected
from remem_vla_ros.sim.ur5_kinematics import KinematicsError

NODE_NAME = 'mock_arm_node'
TRAJECTORY_TOPIC = '/scaled_joint_trajectory_controller/joint_trajectory'
GRIPPER_TOPIC = '/gripper_controller/commands'

PARAMETERS = (
    ParameterSpec('urdf_path', '', 'UR5 URDF file; empty takes example-robot-data ur5_robot.urdf'),
    ParameterSpec('joint_prefix', '', 'prefix of every arm joint name (the UR driver tf_prefix)'),
    ParameterSpec('home_positions_rad', list(DEFAULT_HOME_RAD),
                  'arm pose at start and after ~/reset, rad, in UR joint order',
                  min_value=-2 * math.pi, max_value=2 * math.pi, length=6),
    ParameterSpec('control.rate_hz', 125.0,
                  'controller update and /joint_states rate, Hz (UR CB3 125, e-series 500)',
                  min_value=1.0, max_value=1000.0),
    ParameterSpec('control.interpolate_from_desired_state', True,
                  'bridge into a new trajectory from the last desired state (JTC default), '
                  'else from the measured state'),
    ParameterSpec('control.servo_delay_cycles', 2,
                  'the measured state lags the desired one by this many control cycles',
                  min_value=0, max_value=100),
    ParameterSpec('limits.velocity_scale', 1.0,
                  'fraction of the URDF joint velocity limits a trajectory may use',
                  min_value=0.01, max_value=1.0),
    ParameterSpec('gripper.joint_name', 'robotiq_85_left_knuckle_joint',
                  'name of the gripper joint in /joint_states'),
    ParameterSpec('gripper.closed_position_rad', 0.7929,
                  'gripper joint position when fully closed, rad (Robotiq 2F-85: 0.7929)',
                  min_value=0.01, max_value=math.pi),
    ParameterSpec('gripper.closing_time_s', 0.6,
                  'time to go from fully open to fully closed, s',
                  min_value=0.01, max_value=10.0),
    ParameterSpec('diagnostics.period_s', 1.0, 'period of /diagnostics messages, s',
                  min_value=0.05, max_value=60.0),
)

HELP = f"""usage: ros2 run remem_vla_ros {NODE_NAME} [--ros-args -p NAME:=VALUE ...]

A mock UR5 (Pinocchio, example-robot-data URDF) that behaves like the UR
scaled_joint_trajectory_controller as a client sees it on ROS 2 Jazzy.

Topics: subscribes {TRAJECTORY_TOPIC} (trajectory_msgs/JointTrajectory) and
{GRIPPER_TOPIC} (std_msgs/Float64MultiArray, [0 open .. 1 closed]);
publishes /joint_states, ~/tool0_pose, /diagnostics. Service: ~/reset (std_srvs/Trigger).

{parameters_help(NODE_NAME, PARAMETERS)}
"""


def mock_arm_config(values: dict[str, Any]) -> MockArmConfig:
    """The one adapter from node parameters to the core's config."""
    return MockArmConfig(
        urdf_path=values['urdf_path'],
        joint_prefix=values['joint_prefix'],
        home_positions_rad=tuple(values['home_positions_rad']),
        rate_hz=values['control.rate_hz'],
        interpolate_from_desired_state=values['control.interpolate_from_desired_state'],
        servo_delay_cycles=values['control.servo_delay_cycles'],
        velocity_scale=values['limits.velocity_scale'],
        gripper=GripperConfig(
            joint_name=values['gripper.joint_name'],
            closed_position_rad=values['gripper.closed_position_rad'],
            closing_time_s=values['gripper.closing_time_s']))


class MockArmNode(Node):
    """Thin ROS shell over MockArm."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        values = declare_parameters(self, PARAMETERS)
        try:
            self._arm = MockArm(mock_arm_config(values))
        except TrajectoryRejected as exc:
            raise ParameterError(f"parameter 'home_positions_rad': {exc}") from None
        self._lock = threading.Lock()   # guards self._arm across executor and control thread
        self._period = 1.0 / values['control.rate_hz']
        self._overruns = 0
        self._cycles = 0
        self._gripper_rejected = 0
        # How long after its stamp each stamped trajectory arrived, s: the sender's plan to
        # our receipt (policy_node's smoothing.stamp_trajectories), which a zero stamp hides.
        self._stamp_delays: deque[float] = deque(maxlen=200)

        self._joint_states = self.create_publisher(JointState, '/joint_states', 10)
        self._tool0_pose = self.create_publisher(PoseStamped, '~/tool0_pose', 10)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(JointTrajectory, TRAJECTORY_TOPIC, self._on_trajectory, reliable)
        self.create_subscription(Float64MultiArray, GRIPPER_TOPIC, self._on_gripper, 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._diagnostics_period = values['diagnostics.period_s']
        self._last_diagnostics = (time.monotonic(), 0)
        self.create_timer(self._diagnostics_period, self._publish_diagnostics)

        self._stop = threading.Event()
        self._loop = threading.Thread(target=self._control_loop, name='mock_arm_control',
                                      daemon=True)
        self._loop.start()
        self.get_logger().info(
            f'mock UR5 ready at {values["control.rate_hz"]:g} Hz, '
            f'URDF {self._arm.kinematics.urdf_path}')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- executor callbacks -------------------------------------------------------------------

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        command = trajectory_command_from_msg(msg)
        with self._lock:
            if command.stamp:
                self._stamp_delays.append(self._now() - command.stamp)
            try:
                self._arm.set_trajectory(command, self._now())
            except TrajectoryRejected as exc:
                self.get_logger().error(f'trajectory rejected, holding the previous one: {exc}')

    def _on_gripper(self, msg: Float64MultiArray) -> None:
        with self._lock:
            try:
                self._arm.command_gripper(list(msg.data))
            except GripperCommandRejected as exc:
                self.get_logger().error(f'gripper command rejected: {exc}')

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            self._arm.reset()
        response.success = True
        response.message = 'arm at home, gripper open'
        self.get_logger().info('reset to home')
        return response

    def _publish_diagnostics(self) -> None:
        with self._lock:
            counters = self._arm.controller.counters
            values = {
                'accepted': counters.accepted,
                'rejected_total': counters.rejected_total,
                **{f'rejected.{reason}': n for reason, n in sorted(counters.rejected.items())},
                'limit_violations': counters.limit_violations,
                'gripper_rejected': self._arm.gripper.rejected,
                'loop_overruns': self._overruns,
                'moving': self._arm.controller.is_moving(self._now()),
            }
            if self._stamp_delays:
                delays = np.array(self._stamp_delays) * 1e3
                values['stamp_delay_ms_mean'] = round(float(delays.mean()), 2)
                values['stamp_delay_ms_max'] = round(float(delays.max()), 2)
            cycles = self._cycles
        then, then_cycles = self._last_diagnostics
        now = time.monotonic()
        self._last_diagnostics = (now, cycles)
        values['rate_hz'] = round((cycles - then_cycles) / max(now - then, 1e-9), 2)
        status = DiagnosticStatus(
            name=f'{NODE_NAME}: trajectory controller', hardware_id='mock_ur5',
            level=DiagnosticStatus.WARN if counters.limit_violations else DiagnosticStatus.OK,
            message='limit violations clamped' if counters.limit_violations else 'ok',
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)

    # -- control loop thread ------------------------------------------------------------------

    def _control_loop(self) -> None:
        deadline = time.monotonic()
        while not self._stop.is_set():
            stamp = self.get_clock().now()
            with self._lock:
                state = self._arm.step(stamp.nanoseconds * 1e-9)
                self._cycles += 1
            stamp_msg = stamp.to_msg()
            try:
                self._joint_states.publish(joint_state_msg(state, stamp_msg))
                self._tool0_pose.publish(tool0_pose_msg(state, stamp_msg, 'base_link'))
            except RuntimeError:
                if self.context.ok():
                    raise
                return      # SIGINT shut the context down before destroy_node stopped us
            deadline += self._period
            delay = deadline - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -self._period:
                # A whole cycle was missed: count it and restart the schedule from now
                # instead of bursting to catch up.
                self._overruns += 1
                deadline = time.monotonic()

    def destroy_node(self) -> None:
        self._stop.set()
        self._loop.join(timeout=2.0)
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """Run the node until shutdown; a bad parameter exits 2 with one line naming it."""
    # A short GIL switch interval keeps the control thread on schedule at 500 Hz while the
    # executor thread runs Python callbacks.
    sys.setswitchinterval(0.0005)
    return run_node(NODE_NAME, MockArmNode, (ParameterError, KinematicsError, ValueError), argv)
