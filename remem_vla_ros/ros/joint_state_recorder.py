# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Record /joint_states from a running node: header stamps, arrival times, CPU use of both ends."""
from __future__ import annotations

from dataclasses import dataclass
import os
import time

import numpy as np
import psutil
from sensor_msgs.msg import JointState

from remem_vla_ros.ros.conversions import time_to_seconds
from remem_vla_ros.ros.graph import private_node, spin_until


@dataclass(frozen=True)
class JointStateRecording:
    stamps: np.ndarray          # (T,) header stamps, s
    arrivals: np.ndarray        # (T,) arrival times here, monotonic s
    publisher_cpu_percent: float
    subscriber_cpu_percent: float


def record_joint_states(publisher_pid: int, duration_s: float, warmup_messages: int = 100,
                        topic: str = '/joint_states') -> JointStateRecording:
    """Wait for ``warmup_messages`` on ``topic``, then record for ``duration_s``.

    :param publisher_pid: the publishing process, for its CPU use.
    """
    stamps, arrivals = [], []

    def on_state(msg: JointState) -> None:
        arrivals.append(time.monotonic())
        stamps.append(time_to_seconds(msg.header.stamp))

    with private_node('joint_state_recorder') as (node, executor):
        node.create_subscription(JointState, topic, on_state, 1000)
        spin_until(executor, lambda: len(stamps) > warmup_messages, 30.0, f'{topic} messages')
        publisher, me = psutil.Process(publisher_pid), psutil.Process(os.getpid())
        cpu0 = sum(publisher.cpu_times()[:2]), sum(me.cpu_times()[:2])
        first, t0 = len(stamps), time.monotonic()
        while time.monotonic() < t0 + duration_s:
            executor.spin_once(timeout_sec=0.01)
        wall = time.monotonic() - t0
        cpu1 = sum(publisher.cpu_times()[:2]), sum(me.cpu_times()[:2])
    return JointStateRecording(
        stamps=np.array(stamps[first:]), arrivals=np.array(arrivals[first:]),
        publisher_cpu_percent=(cpu1[0] - cpu0[0]) / wall * 100,
        subscriber_cpu_percent=(cpu1[1] - cpu0[1]) / wall * 100)
