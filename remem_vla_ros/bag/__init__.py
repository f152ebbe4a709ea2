# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 recordings to LeRobot v3.0 datasets (bag2dataset), through rosbags: no ROS needed."""
