# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""How many CPU cores this process may use, and a side-by-side job's share of them.

Why a share and not torch's default: two torch processes on 2 cores, each on torch's default 2
threads, ran a training step 16 times slower than on one each (BENCHMARKS.md, forty-first and
forty-fifth attempts).
"""
from __future__ import annotations

import os


def cores() -> int:
    """The cores this process may run on (its affinity, not the machine's count)."""
    return len(os.sched_getaffinity(0))


def threads_per_job(jobs: int) -> int:
    """Torch threads for one of ``jobs`` processes run side by side."""
    return max(1, cores() // jobs)
