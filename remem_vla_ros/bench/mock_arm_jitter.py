# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""mock_arm_node /joint_states period jitter and CPU use, against a bare-loop baseline.

For each rate: start mock_arm_node, record /joint_states for a fixed time, and report the
period between header stamps (publisher side: how well the control loop keeps its schedule) and
between arrivals here (subscriber side: what a client sees), as p50/p99 of |period - nominal|,
plus CPU use of the node and of the subscriber in % of one core. The baseline is a bare Python
loop on the same absolute-deadline schedule in this process, measured in the same run, so the
ratio says what ROS and the node add on top of the machine's own timer jitter.
"""
from __future__ import annotations

import json
import os
import platform
import tempfile
import time

import numpy as np

from remem_vla_ros.ros.processes import isolate_ros_graph, NodeProcess


def _jitter_stats(times: np.ndarray, rate_hz: float) -> dict:
    periods = np.diff(times)
    jitter = np.abs(periods - 1.0 / rate_hz) * 1e3
    return {
        'samples': int(periods.size),
        'period_ms_mean': round(float(periods.mean() * 1e3), 4),
        'jitter_ms_p50': round(float(np.percentile(jitter, 50)), 4),
        'jitter_ms_p99': round(float(np.percentile(jitter, 99)), 4),
        'jitter_ms_max': round(float(jitter.max()), 4),
    }


def bare_loop_baseline(rate_hz: float, duration_s: float) -> dict:
    """The same schedule as the node's control loop, doing nothing: the machine's floor."""
    period = 1.0 / rate_hz
    wakes = []
    deadline = time.monotonic()
    end = deadline + duration_s
    while deadline < end:
        wakes.append(time.monotonic())
        deadline += period
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return _jitter_stats(np.array(wakes), rate_hz)


def measure_node(rate_hz: float, duration_s: float) -> dict:
    from remem_vla_ros.ros.joint_state_recorder import record_joint_states

    arm = NodeProcess('mock_arm_node', ['--ros-args', '-p', f'control.rate_hz:={rate_hz}'],
                      log_dir=tempfile.mkdtemp(prefix='remem_vla_bench_'))
    try:
        recording = record_joint_states(arm.pid, duration_s, warmup_messages=int(rate_hz))
    finally:
        arm.stop()
    return {
        'publisher_stamps': _jitter_stats(recording.stamps, rate_hz),
        'subscriber_arrivals': _jitter_stats(recording.arrivals, rate_hz),
        'cpu_percent_of_one_core': {
            'mock_arm_node': round(recording.publisher_cpu_percent, 1),
            'subscriber': round(recording.subscriber_cpu_percent, 1)},
    }


def run(rates_hz: list[float], duration_s: float) -> int:
    isolate_ros_graph()
    results = {}
    for rate in rates_hz:
        baseline = bare_loop_baseline(rate, min(duration_s, 10.0))
        measured = measure_node(rate, duration_s)
        measured['bare_loop_baseline'] = baseline
        measured['publisher_p99_over_baseline_p99'] = round(
            measured['publisher_stamps']['jitter_ms_p99'] / max(baseline['jitter_ms_p99'], 1e-6),
            2)
        results[f'{rate:g}Hz'] = measured
    print(json.dumps({
        'benchmark': 'mock_arm_jitter',
        'duration_s_per_rate': duration_s,
        'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                    'processor': platform.machine()},
        'results': results,
    }, indent=2))
    return 0
