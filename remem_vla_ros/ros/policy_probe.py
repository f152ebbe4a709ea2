# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS side of the policy_node benchmark: start the nodes, feed cameras, read diagnostics."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import psutil

from remem_vla_ros.ros.processes import NodeProcess, isolate_ros_graph

CAMERAS = ('/wrist_camera/color/image_raw', '/third_person_camera/color/image_raw')


def measure(checkpoint: Path, duration_s: float, warmup_s: float, log_dir: Path
            ) -> tuple[dict[str, str], list[tuple[float, float]], dict[str, int]]:
    """Run mock_arm_node + policy_node with two 256x256 cameras at 30 Hz from here.

    :return: policy_node's last diagnostics, (t, RSS MB) each second, and the tick and overrun
        counters when the measurement started (after ``warmup_s``).
    """
    isolate_ros_graph()
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Image

    from remem_vla_ros.ros.graph import private_node, spin_until

    arm = NodeProcess('mock_arm_node', ['--ros-args', '-p', 'diagnostics.period_s:=1.0'],
                      log_dir=log_dir)
    policy = NodeProcess('policy_node', ['--ros-args', '-p', f'checkpoint:={checkpoint}', '-p',
                                         'auto_start:=true', '-p', 'diagnostics.period_s:=1.0'],
                         log_dir=log_dir)
    diagnostics: dict[str, str] = {}
    samples: list[tuple[float, float]] = []
    try:
        with private_node('policy_bench') as (node, executor):
            publishers = [node.create_publisher(Image, t, 10) for t in CAMERAS]
            image = np.random.default_rng(0).integers(0, 256, (256, 256, 3),
                                                      dtype=np.uint8).tobytes()

            def publish() -> None:
                for p in publishers:
                    msg = Image(height=256, width=256, encoding='rgb8', step=768, data=image)
                    msg.header.stamp = node.get_clock().now().to_msg()
                    p.publish(msg)

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name == 'policy_node: policy':
                        diagnostics.clear()
                        diagnostics.update({kv.key: kv.value for kv in status.values})

            node.create_timer(1 / 30, publish)
            node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
            spin_until(executor, lambda: int(diagnostics.get('executed_ticks', 0)) > 0, 120,
                       'policy_node executing')
            process = psutil.Process(policy.pid)
            end_warmup = time.monotonic() + warmup_s
            spin_until(executor, lambda: time.monotonic() > end_warmup, warmup_s + 5, 'warm-up')
            start_counts = {k: int(diagnostics[k]) for k in ('executed_ticks', 'overruns')}
            start = time.monotonic()
            next_sample = start
            while time.monotonic() - start < duration_s:
                executor.spin_once(timeout_sec=0.01)
                if time.monotonic() >= next_sample:
                    samples.append((time.monotonic() - start, process.memory_info().rss / 1e6))
                    next_sample += 1.0
            return dict(diagnostics), samples, start_counts
    finally:
        policy.stop()
        arm.stop()
