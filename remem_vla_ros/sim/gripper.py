# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""A Robotiq 2F-85-like gripper: a normalised command in, a finger joint moving at finite speed.

Commands follow the forward command controller convention with one value: 0 = open, 1 = closed
(fractions allowed). The reported joint is the finger knuckle in radians, 0 (open) to about
0.79 rad (closed) as the Robotiq ROS driver reports it. The 2F-85 closes its 85 mm stroke at
up to 150 mm/s, about 0.6 s end to end, which is the default closing time.
"""
from __future__ import annotations

from dataclasses import dataclass
import math


class GripperCommandRejected(ValueError):
    """A gripper command that is not one finite value in [0, 1]."""


@dataclass(frozen=True)
class GripperConfig:
    """Gripper geometry and speed."""

    joint_name: str = 'robotiq_85_left_knuckle_joint'
    closed_position_rad: float = 0.7929
    closing_time_s: float = 0.6

    def __post_init__(self) -> None:
        if not self.closed_position_rad > 0:
            raise ValueError(f'closed_position_rad must be > 0, got {self.closed_position_rad}')
        if not self.closing_time_s > 0:
            raise ValueError(f'closing_time_s must be > 0, got {self.closing_time_s}')


class GripperModel:
    """Moves the finger joint toward the commanded opening at constant speed."""

    def __init__(self, config: GripperConfig) -> None:
        self.config = config
        self._speed = config.closed_position_rad / config.closing_time_s  # rad/s
        self.rejected = 0
        self.reset()

    def reset(self) -> None:
        """Open, at rest."""
        self.position = 0.0
        self.velocity = 0.0
        self._target = 0.0

    @property
    def target(self) -> float:
        """The commanded finger position, rad."""
        return self._target

    def command(self, values: list[float]) -> None:
        """Take a forward-command message's data.

        :param values: exactly one value in [0, 1].
        :raises GripperCommandRejected: otherwise; the previous command stays in force.
        """
        if len(values) != 1 or not math.isfinite(values[0]) or not 0.0 <= values[0] <= 1.0:
            self.rejected += 1
            raise GripperCommandRejected(
                f'gripper command must be one value in [0, 1] (0 open, 1 closed), got {values}')
        self._target = values[0] * self.config.closed_position_rad

    def update(self, dt: float) -> None:
        """Advance by dt seconds."""
        error = self._target - self.position
        step = math.copysign(min(abs(error), self._speed * dt), error)
        self.position += step
        self.velocity = step / dt if dt > 0 else 0.0
