# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Which instant a tick observes: the frames' capture, with the joint state of that instant.

bag2dataset pairs every frame with the latest joint state at or before its grid time, so a
training sample shows frames and joints of one instant. In real time a tick's newest frames
are tens of ms older than its newest joint state (a camera period plus transport: 19-32 ms on
the simulated graph, BENCHMARKS.md fifteenth attempt), and a moving arm is elsewhere in the
frames than in the joints. So the tick pairs the frames with the joint state of their capture
stamp, and the controller keeps the chunk on that instant's clock. Pure: no ROS.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import threading
from typing import Any


@dataclass(frozen=True)
class Observed:
    age_s: float        # how long before the tick the frames were captured
    joints: Any         # the joint state then (whatever the history holds)


class JointHistory:
    """The last ``capacity`` joint states by header stamp (ns), for pairing with frames.
    Thread-safe: policy_node adds from its executor and reads from its tick thread (a deque
    appended to while another thread iterates it raises)."""

    def __init__(self, capacity: int = 128) -> None:
        self._stamps: deque[int] = deque(maxlen=capacity)
        self._values: deque[Any] = deque(maxlen=capacity)
        self._lock = threading.Lock()

    def add(self, stamp_ns: int, value: Any) -> None:
        with self._lock:
            if self._stamps and stamp_ns < self._stamps[-1]:
                # The clock ran back (a bag replayed, sim time reset): start again.
                self._stamps.clear()
                self._values.clear()
            self._stamps.append(stamp_ns)
            self._values.append(value)

    def at(self, stamp_ns: int) -> Any | None:
        """The latest state at or before ``stamp_ns`` (as bag2dataset selects); None when the
        history starts after it."""
        with self._lock:
            for stamp, value in zip(reversed(self._stamps), reversed(self._values)):
                if stamp <= stamp_ns:
                    return value
        return None


def observed_instant(frame_stamps_ns: list[int], now_ns: int, history: JointHistory,
                     max_age_s: float) -> Observed | None:
    """The instant the tick's frames show: the oldest frame's capture stamp, with the joint
    state then. None (observe at the tick, with the newest joints) when a frame is unstamped,
    stamped ahead of ``now_ns`` or more than ``max_age_s`` before it (a camera on another
    clock), or the joint history does not reach back to it."""
    if not frame_stamps_ns or min(frame_stamps_ns) <= 0:
        return None
    captured = min(frame_stamps_ns)
    age_s = (now_ns - captured) / 1e9
    if not 0.0 <= age_s <= max_age_s:
        return None
    joints = history.at(captured)
    return None if joints is None else Observed(age_s, joints)
