# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Binary gripper state with hysteresis: the dataset's gripper channel (bag2dataset) and the
command sent from the chunk's gripper channel (policy_node, only on a change)."""
from __future__ import annotations


class Hysteresis:
    """Closed above threshold + h/2, open below threshold - h/2, unchanged in between."""

    def __init__(self, threshold: float, hysteresis: float,
                 closed: bool | None = False) -> None:
        self.threshold = threshold
        self.lo, self.hi = threshold - hysteresis / 2, threshold + hysteresis / 2
        self.closed = closed                 # None: unknown, the first value decides

    def __call__(self, value: float) -> float:
        if self.closed is None:
            self.closed = value > self.threshold
        elif self.closed and value < self.lo:
            self.closed = False
        elif not self.closed and value > self.hi:
            self.closed = True
        return 1.0 if self.closed else 0.0


class GripperCommander:
    """The command to send for the chunk's gripper value (0 open, 1 closed), on change only.

    A change is held at least ``min_hold_s``, and taken only when the chunk itself keeps it
    that long (its rows ahead, at ``fps``). Why: while the arm rests at a grasp, nothing in
    the frame says how long it has rested, so every tick's chunk samples anew when to close.
    The tick that first says "now" closes the gripper; the next (fingers still closing) may
    say "open for 0.3 s, then close" and, taken row by row, reopen it. The experts never
    change the gripper twice within 0.7 s, and a real gripper takes about that long to close.
    """

    def __init__(self, threshold: float = 0.5, hysteresis: float = 0.2,
                 min_hold_s: float = 0.0, fps: float = 10.0) -> None:
        self.state = Hysteresis(threshold, hysteresis, closed=None)
        self.min_hold_s = min_hold_s
        self.hold_rows = max(int(round(min_hold_s * fps)), 1)
        self.changed_at: float | None = None

    @property
    def closed(self) -> bool | None:
        return self.state.closed

    def update(self, value: float, now: float = 0.0, ahead=()) -> float | None:
        """The command to send now (0.0 or 1.0), or None when nothing changes.

        :param now: s, a monotonic clock (only the min-hold rule reads it).
        :param ahead: the chunk's gripper values after ``value``, one per frame: a change
            they revert within ``min_hold_s`` is not taken.
        """
        if self.changed_at is not None and now - self.changed_at < self.min_hold_s:
            return None
        before = self.state.closed
        command = self.state(value)
        if self.state.closed == before:
            return None
        kept = ahead[:self.hold_rows - 1]
        if before is not None and any((v < self.state.lo) if self.state.closed
                                      else (v > self.state.hi) for v in kept):
            self.state.closed = before           # the chunk reverts it: a blip, not a change
            return None
        if before is not None:       # the first decision of an episode starts no hold
            self.changed_at = now
        return command

    def reset(self) -> None:
        self.state.closed = None
        self.changed_at = None
