# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The only subpackage that imports rclpy or message packages: conversions and nodes."""
