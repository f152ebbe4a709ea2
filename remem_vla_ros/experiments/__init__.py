# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Experiments that run the whole loop: demos -> dataset -> training -> closed-loop evaluation."""
