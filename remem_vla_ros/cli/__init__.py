# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Command-line entry points: the ``remem-vla`` CLI and the ``ros2 run`` executables."""
