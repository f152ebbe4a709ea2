# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""PolicyRunner: a checkpoint turned into one chunk per tick, holding the episode's memory."""
