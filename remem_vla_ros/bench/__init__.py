# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark scripts; each prints one JSON object. Results go to BENCHMARKS.md."""
