# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The one main() every node runs: init, build, spin, shut down cleanly (ros2/demos style)."""
from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def run_node(name: str, make_node: Callable[[], Node], startup_errors: tuple[type, ...],
             argv: list[str] | None = None,
             make_executor: Callable[[], Executor] = SingleThreadedExecutor) -> int:
    """Spin ``make_node()`` until shutdown.

    :return: 0 on a clean shutdown; 2 when the node cannot start (one line on stderr naming
        the problem, never a traceback).
    """
    rclpy.init(args=argv)
    try:
        node = make_node()
    except startup_errors as exc:
        print(f'{name}: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = make_executor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's SIGINT handler shuts the context down under the spinning executor; one that
        # is building its wait set right then raises RCLError instead of returning
        # (ros2/rclpy#398, ros2/ros2cli#854). With the context down that is a clean shutdown.
        if node.context.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
