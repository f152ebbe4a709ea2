# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The instant a tick observes: frames' capture stamps paired with the joint state then."""

import pytest

from remem_vla_ros.control.observation import JointHistory, observed_instant

MS = 1_000_000


def history_every_8_ms(start_ms=1000, end_ms=1100):
    history = JointHistory()
    for t in range(start_ms, end_ms + 1, 8):
        history.add(t * MS, f'joints@{t}')
    return history


def test_frames_pair_with_the_latest_joint_state_at_or_before_their_capture():
    history = history_every_8_ms()
    # Wrist captured at 1060 ms, third person at 1050: the oldest decides (bag2dataset pairs
    # every stream at one instant; the newer frame still shows the scene of then or later).
    observed = observed_instant([1060 * MS, 1050 * MS], 1100 * MS, history, 0.2)
    assert observed.age_s == pytest.approx(0.05)
    assert observed.joints == 'joints@1048'          # not the newest, joints@1096
    assert observed_instant([1048 * MS], 1100 * MS, history, 0.2).joints == 'joints@1048'


@pytest.mark.parametrize('stamps, why', [
    ([0, 1050 * MS], 'an unstamped frame'),
    ([1150 * MS], 'stamped after the tick: another clock'),
    ([500 * MS], 'stamped 0.6 s back while the bound is 0.2 s: another clock'),
    ([990 * MS], 'older than the joint history'),
    ([], 'no frames'),
])
def test_no_usable_capture_stamp_observes_at_the_tick(stamps, why):
    assert observed_instant(stamps, 1100 * MS, history_every_8_ms(), 0.2) is None, why


def test_a_clock_that_runs_back_starts_the_history_again():
    history = history_every_8_ms()
    history.add(10 * MS, 'after the jump')
    assert history.at(1050 * MS) == 'after the jump'
    assert history.at(5 * MS) is None


def test_the_history_keeps_only_its_capacity():
    history = JointHistory(capacity=3)
    for t in range(5):
        history.add(t, t)
    assert history.at(1) is None and history.at(2) == 2 and history.at(100) == 4


def test_reading_while_another_thread_adds_is_safe():
    """policy_node adds from its executor thread while the tick thread reads: a deque appended
    to during iteration raises, and a tick that raises holds the arm."""
    import sys
    import threading

    history = JointHistory()
    for t in range(128):
        history.add(t, t)
    stop = threading.Event()

    def add():
        t = 128
        while not stop.is_set():
            history.add(t, t)
            t += 1
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)          # switch threads as often as possible
    writer = threading.Thread(target=add)
    writer.start()
    try:
        for _ in range(20000):
            history.at(0)                # walks the whole history: None, or raises if unsafe
    finally:
        stop.set()
        writer.join()
        sys.setswitchinterval(interval)
