# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""`remem-vla demo` (until the policy exists): mock_arm_node driven by a scripted 10 Hz client.

The client streams what policy_node will stream: every 100 ms a 1 s trajectory with positions
and velocities (cubic interpolation) sampled from a smooth reference, ending at rest. It reports
how closely /joint_states follows the reference and at what rates everything ran.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.ros.conversions import time_to_seconds, trajectory_msg_from_command
from remem_vla_ros.ros.graph import private_node, spin_until, wait_for_subscribers
from remem_vla_ros.ros.processes import isolate_ros_graph, NodeProcess
from remem_vla_ros.sim.mock_arm import DEFAULT_HOME_RAD
from remem_vla_ros.sim.trajectory_controller import TrajectoryCommand, TrajectoryPoint
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES

HOME = np.array(DEFAULT_HOME_RAD)
AMPLITUDE_RAD = np.array([0.4, 0.25, 0.3, 0.3, 0.3, 0.5])
FREQUENCY_HZ = 0.25
STREAM_HZ = 10.0
HORIZON_S = 1.0


def reference(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A smooth sweep of every joint, starting at rest at home: positions, velocities (T, 6)."""
    t = np.atleast_1d(t)[:, None]
    w = 2 * math.pi * FREQUENCY_HZ
    return HOME + AMPLITUDE_RAD * (1 - np.cos(w * t)), AMPLITUDE_RAD * w * np.sin(w * t)


def chunk(t0: float) -> TrajectoryCommand:
    """The trajectory sent at t0 (seconds since the demo start), ending at rest."""
    offsets = np.arange(1, int(HORIZON_S * STREAM_HZ) + 1) / STREAM_HZ
    q, qd = reference(t0 + offsets)
    qd[-1] = 0.0
    return TrajectoryCommand(list(UR_JOINT_NAMES), [
        TrajectoryPoint(float(dt), q[i].tolist(), qd[i].tolist()) for i, dt in enumerate(offsets)])


def run_demo(duration_s: float = 8.0, rate_hz: float = 125.0) -> int:
    domain = isolate_ros_graph()
    print(f'ROS graph: domain {domain}, discovery on localhost only')
    arm = NodeProcess('mock_arm_node', ['--ros-args', '-p', f'control.rate_hz:={rate_hz}'],
                      log_dir=tempfile.mkdtemp(prefix='remem_vla_demo_'))
    states: list[tuple[float, np.ndarray]] = []
    send_times: list[float] = []
    try:
        with private_node('trajectory_demo_client') as (node, executor):
            node.create_subscription(JointState, '/joint_states', lambda m: states.append(
                (time_to_seconds(m.header.stamp), np.array(m.position[:6]))), 100)
            publisher = node.create_publisher(
                JointTrajectory, '/scaled_joint_trajectory_controller/joint_trajectory',
                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            print('starting mock_arm_node and waiting for discovery ...')
            spin_until(executor, lambda: bool(states), 30.0, '/joint_states from mock_arm_node')
            wait_for_subscribers(executor, publisher, 30.0)
            start = node.get_clock().now().nanoseconds * 1e-9
            print(f'streaming 1 s trajectories at {STREAM_HZ:g} Hz for {duration_s:g} s ...')
            wall_start = time.monotonic()
            while time.monotonic() - wall_start < duration_s:
                next_send = wall_start + len(send_times) / STREAM_HZ
                executor.spin_once(timeout_sec=max(0.0, next_send - time.monotonic()))
                if time.monotonic() >= next_send:
                    now = node.get_clock().now().nanoseconds * 1e-9
                    publisher.publish(trajectory_msg_from_command(chunk(now - start)))
                    send_times.append(now)
            spin_until(executor, lambda: states[-1][0] > send_times[-1] + 0.05, 5.0,
                       'the states after the last trajectory')
    finally:
        code = arm.stop()
    sent = len(send_times)
    log = arm.log()
    rejected = log.count('trajectory rejected')
    # Compare after the first second, once the stream has settled; the measured state lags
    # the desired one by 2 control cycles, part of what the error shows.
    stamps = np.array([s for s, _ in states])
    measured = np.stack([q for _, q in states])
    window = (stamps > start + 1.0) & (stamps <= send_times[-1])
    expected, _ = reference(stamps[window] - start)
    error = np.abs(measured[window] - expected)
    periods = np.diff(stamps[window])
    print()
    print(f'joint_states: {1 / periods.mean():.1f} Hz (target {rate_hz:g}), period p99 '
          f'{np.percentile(periods, 99) * 1e3:.2f} ms')
    send_rate = (sent - 1) / (send_times[-1] - send_times[0])
    print(f'trajectories: {sent} sent at {send_rate:.1f} Hz, {rejected} rejected')
    print('tracking error vs reference (rad), per joint:')
    for name, rms, peak in zip(UR_JOINT_NAMES, np.sqrt((error ** 2).mean(0)), error.max(0)):
        print(f'  {name:<20} rms {rms:.4f}  max {peak:.4f}')
    print(f'mock_arm_node exited with {code}')
    return 0 if rejected == 0 and code == 0 else 1


if __name__ == '__main__':
    sys.exit(run_demo())
