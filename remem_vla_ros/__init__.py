# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""ReMem-VLA on a UR5 with ROS 2 Jazzy. See DESIGN.md for how the subpackages fit."""

__version__ = '0.1.0'
