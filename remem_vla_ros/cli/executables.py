# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""main() of every ``ros2 run remem_vla_ros <exe>`` node executable.

Each answers ``--help`` before rclpy is initialised (and before torch is loaded), so help
never starts ROS.
"""
from __future__ import annotations

import importlib
import sys


def _wants_help(argv: list[str]) -> bool:
    ours = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    return '-h' in ours or '--help' in ours


def _run(module: str, argv: list[str] | None) -> int:
    """Print the node module's HELP, or run its main()."""
    argv = sys.argv if argv is None else argv
    node = importlib.import_module(f'remem_vla_ros.ros.{module}')
    if _wants_help(argv[1:]):
        print(node.HELP)
        return 0
    return node.main(argv)


def mock_arm_node(argv: list[str] | None = None) -> int:
    """ros2 run remem_vla_ros mock_arm_node."""
    return _run('mock_arm_node', argv)


def policy_node(argv: list[str] | None = None) -> int:
    """ros2 run remem_vla_ros policy_node (torch loads only when the node starts)."""
    return _run('policy_node', argv)


def sim_scene_node(argv: list[str] | None = None) -> int:
    """ros2 run remem_vla_ros sim_scene_node."""
    return _run('sim_scene_node', argv)
