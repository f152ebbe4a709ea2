# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""main() of every ``ros2 run remem_vla_ros <exe>`` executable.

Each answers ``--help`` before rclpy is initialised, so help never starts ROS.
"""
from __future__ import annotations

import sys


def _wants_help(argv: list[str]) -> bool:
    ours = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    return '-h' in ours or '--help' in ours


def mock_arm_node(argv: list[str] | None = None) -> int:
    """ros2 run remem_vla_ros mock_arm_node."""
    argv = sys.argv if argv is None else argv
    from remem_vla_ros.ros import mock_arm_node as node
    if _wants_help(argv[1:]):
        print(node.HELP)
        return 0
    return node.main(argv)


def policy_node(argv: list[str] | None = None) -> int:
    """ros2 run remem_vla_ros policy_node."""
    argv = sys.argv if argv is None else argv
    if _wants_help(argv[1:]):
        from remem_vla_ros.ros.policy_node import HELP
        print(HELP)
        return 0
    from remem_vla_ros.ros import policy_node as node
    return node.main(argv)
