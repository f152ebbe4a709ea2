# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The gripper command from the chunk's gripper channel: hysteresis, sent only on a change."""
from __future__ import annotations


class GripperCommander:
    """Closes above threshold + h/2, opens below threshold - h/2 (0 open, 1 closed)."""

    def __init__(self, threshold: float = 0.5, hysteresis: float = 0.2) -> None:
        self.lo, self.hi = threshold - hysteresis / 2, threshold + hysteresis / 2
        self.closed: bool | None = None      # unknown until the first command

    def update(self, value: float) -> float | None:
        """The command to send now (0.0 or 1.0), or None when nothing changes."""
        closed = self.closed
        if closed is None:
            closed = value > 0.5 * (self.lo + self.hi)
        elif closed and value < self.lo:
            closed = False
        elif not closed and value > self.hi:
            closed = True
        if closed == self.closed:
            return None
        self.closed = closed
        return 1.0 if closed else 0.0

    def reset(self) -> None:
        self.closed = None
