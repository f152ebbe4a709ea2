# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Pure simulation cores (no rclpy): UR5 kinematics, JTC emulation, gripper, mock arm."""
