# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""ReMem-VLA in pure PyTorch (no ROS). Paper section 3; DESIGN.md section 4."""
