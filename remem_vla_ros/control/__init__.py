# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Pure deployment logic (no ROS): smoothing, safety gates, gripper command, the tick."""
