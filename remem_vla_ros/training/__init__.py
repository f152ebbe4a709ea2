# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Training: slot-streaming trainer, schedule, distributed helpers, resumable state."""
