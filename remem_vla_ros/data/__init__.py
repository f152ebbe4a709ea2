# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""LeRobot v3.0 datasets: the writer's format pieces, the reader, statistics (no ROS, no torch)."""
