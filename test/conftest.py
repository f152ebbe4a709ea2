# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS test harness every test uses.

- The session runs in a ROS graph of its own: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a
  per-session ROS_DOMAIN_ID, set before anything imports rclpy, inherited by every child.
- ``ros``: an in-process probe node on a private rclpy Context with its own executor.
- ``launch``: starts installed executables as processes, keeps their logs, always stops them,
  and prints their logs when the test failed.
- One torch thread per process (OMP_NUM_THREADS=1 unless set), inherited by every child: the
  tiny presets gain nothing from more, and the tests that run two processes side by side (the
  ablation's jobs, a graph's nodes) on a 2-core machine otherwise oversubscribe it. A CI run
  beside one other process timed out the ablation test at 300 s that way (57 s with one).
"""
from __future__ import annotations

import os
from pathlib import Path
import tempfile
import time

import pytest

from remem_vla_ros.ros.processes import isolate_ros_graph, NodeProcess

# Before any rclpy import: the graph of this session stays on loopback in its own domain.
DOMAIN_ID = isolate_ros_graph()
os.environ.setdefault('OMP_NUM_THREADS', '1')     # before torch is imported (nothing has yet)

from remem_vla_ros.ros.graph import spin_until  # noqa: E402  (imports rclpy)
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='remem_vla_ros_roslog_'))


def pytest_report_header(config: pytest.Config) -> str:
    return (f'ROS graph: ROS_DOMAIN_ID={DOMAIN_ID}, '
            f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}')


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    report = yield
    setattr(item, f'report_{report.when}', report)
    return report


class RosProbe:
    """A test node with its executor on a private Context; spins only when asked."""

    def __init__(self, node, executor) -> None:
        self.node = node
        self.executor = executor

    def spin_until(self, condition, timeout_s: float = 15.0, what: str = 'a condition') -> None:
        spin_until(self.executor, condition, timeout_s, what)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for a fixed time (to observe, never to synchronise)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)


@pytest.fixture
def ros():
    from remem_vla_ros.ros.graph import private_node
    with private_node('test_probe') as (node, executor):
        yield RosProbe(node, executor)


@pytest.fixture
def launch(request: pytest.FixtureRequest, tmp_path: Path):
    """Factory: ``launch('mock_arm_node', '--ros-args', ...)`` -> a running NodeProcess."""
    started: list[NodeProcess] = []

    def start(executable: str, *args: str) -> NodeProcess:
        process = NodeProcess(executable, args, log_dir=tmp_path)
        started.append(process)
        return process

    yield start
    unclean = []
    for process in started:
        # A node still running is stopped with SIGINT, as ros2 launch does: it must exit 0
        # without a traceback (rclpy's shutdown races; node_main.py). Nodes a test killed or
        # that exited by design are the test's business.
        was_running = process.running()
        code = process.stop()
        if was_running and (code != 0 or 'Traceback' in process.log()):
            unclean.append(f'{process.name} (exit {code})')
    failed = any(getattr(getattr(request.node, f'report_{when}', None), 'failed', False)
                 for when in ('setup', 'call'))
    if failed or unclean:
        for process in started:
            print(f'----- log of {process.name} (pid {process.pid}) -----')
            print(process.log()[-8000:])
    assert not unclean, f'not a clean shutdown on SIGINT: {", ".join(unclean)}'
