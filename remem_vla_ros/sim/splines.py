# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Piecewise polynomial joint trajectories, interpolated the way joint_trajectory_controller does.

The degree of each segment follows what its two end points carry: positions only -> linear,
positions + velocities -> cubic Hermite, + accelerations -> quintic. This is JTC's
``interpolate_between_points`` rule, so a client sees the same motion as on the real controller.
"""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Waypoint:
    """A joint state at an absolute time; velocity/acceleration None when not given."""

    time: float
    positions: np.ndarray                   # (J,)
    velocities: np.ndarray | None = None    # (J,)
    accelerations: np.ndarray | None = None  # (J,)


def segment_degree(a: Waypoint, b: Waypoint) -> int:
    """Polynomial degree between two waypoints, by what both carry (JTC's rule)."""
    if a.velocities is None or b.velocities is None:
        return 1
    if a.accelerations is None or b.accelerations is None:
        return 3
    return 5


def _coefficients(a: Waypoint, b: Waypoint) -> np.ndarray:
    """Coefficients c0..c5 of p(s) = sum c_k s^k on s in [0, T], shape (6, J)."""
    T = b.time - a.time
    p0, p1 = a.positions, b.positions
    c = np.zeros((6, p0.shape[0]))
    c[0] = p0
    degree = segment_degree(a, b)
    if degree == 1:
        c[1] = (p1 - p0) / T
    elif degree == 3:
        v0, v1 = a.velocities, b.velocities
        c[1] = v0
        c[2] = (3.0 * (p1 - p0) - (2.0 * v0 + v1) * T) / T**2
        c[3] = (2.0 * (p0 - p1) + (v0 + v1) * T) / T**3
    else:
        v0, v1 = a.velocities, b.velocities
        a0, a1 = a.accelerations, b.accelerations
        c[1] = v0
        c[2] = 0.5 * a0
        c[3] = (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * T
                - (3.0 * a0 - a1) * T**2) / (2 * T**3)
        c[4] = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T**2) / (
            2 * T**4)
        c[5] = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * T - (a0 - a1) * T**2) / (2 * T**5)
    return c


_POWERS = np.arange(6)


class PiecewiseTrajectory:
    """A continuous-time joint trajectory through waypoints; holds the last one at rest after."""

    def __init__(self, waypoints: list[Waypoint]) -> None:
        """Build the segments.

        :param waypoints: at least one, with strictly increasing times.
        """
        if not waypoints:
            raise ValueError('a trajectory needs at least one waypoint')
        times = [w.time for w in waypoints]
        if any(t1 <= t0 for t0, t1 in zip(times, times[1:])):
            raise ValueError('waypoint times must increase strictly')
        self.waypoints = waypoints
        self._times = times
        self._coeffs = [_coefficients(a, b) for a, b in zip(waypoints, waypoints[1:])]
        self._coeff_stack = np.stack(self._coeffs) if self._coeffs else None  # (S, 6, J)

    @property
    def start_time(self) -> float:
        return self._times[0]

    @property
    def end_time(self) -> float:
        return self._times[-1]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at absolute time t, each (J,).

        Before the first waypoint the first one is held, after the last the last one, at rest.
        """
        if t <= self._times[0] or t >= self._times[-1]:
            w = self.waypoints[0] if t <= self._times[0] else self.waypoints[-1]
            zero = np.zeros_like(w.positions)
            return w.positions.copy(), zero, zero.copy()
        i = bisect_right(self._times, t) - 1
        c = self._coeffs[i]
        s = t - self._times[i]
        sp = s ** _POWERS                                            # (6,) s^k
        p = sp @ c
        v = (_POWERS[1:] * sp[:-1]) @ c[1:]
        a = (_POWERS[2:] * (_POWERS[2:] - 1) * sp[:-2]) @ c[2:]
        return p, v, a

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at many times at once, each (T, J); vectorised ``sample``.

        Used to check a whole plan against the limits without a Python loop per sample.
        """
        times = np.asarray(times, dtype=float)
        first, last = self.waypoints[0].positions, self.waypoints[-1].positions
        positions = np.where((times <= self._times[0])[:, None], first, last)
        velocities = np.zeros_like(positions)
        if self._coeff_stack is None:
            return positions, velocities
        inside = (times > self._times[0]) & (times < self._times[-1])
        t = times[inside]
        index = np.searchsorted(self._times, t, side='right') - 1
        s = t - np.asarray(self._times)[index]
        powers = s[:, None] ** _POWERS                                      # (T, 6)
        c = self._coeff_stack[index]                                        # (T, 6, J)
        positions[inside] = np.einsum('tk,tkj->tj', powers, c)
        velocities[inside] = np.einsum('tk,tkj->tj', _POWERS[1:] * powers[:, :-1], c[:, 1:])
        return positions, velocities
