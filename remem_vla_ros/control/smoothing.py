# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Action chunk -> a smooth joint trajectory with ruckig as an online filter (REFERENCE.md).

The community ruckig cannot take a 30-point chunk as waypoints (that needs its cloud API), so it
tracks the chunk instead: at every output step it moves toward the reference interpolated
``lookahead_s`` ahead (with that point's finite-difference velocity), within the velocity,
acceleration and jerk limits, starting from the last commanded state. After the reference ends
it brings the arm to rest exactly on the last target: every trajectory ends at rest, so if the
node stops publishing, the robot stops by itself.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import (ControlInterface, InputParameter, OutputParameter, Result, Ruckig,
                    RuckigError)


class SmoothingError(RuntimeError):
    """ruckig could not produce a trajectory; nothing must be published."""


@dataclass(frozen=True)
class SmoothingConfig:
    # Output points per second (ruckig's cycle); the arm's controller interpolates between
    # them. At 25 the arm's path differs by ~2 mrad, and yet the committed checkpoint's
    # closed loop fell from 25 to 11 of 60 episodes in fast mode (BENCHMARKS.md, fourteenth
    # attempt): its return decision is that fragile. policy_node and fast mode share this.
    rate_hz: float = 50.0
    lookahead_s: float = 0.1
    max_velocity: float = 1.0           # rad/s, every joint (the UR5 allows pi)
    # What the demos need: the simulated experts reach 5.2 rad/s^2 (p99, 10 Hz differences) and
    # at 2 rad/s^2 / 20 rad/s^3 even the expert's own chunks fail every task (BENCHMARKS.md,
    # "expert-chunks"). 5 rad/s^2 is what MoveIt's UR config uses (the UR5 states none).
    max_acceleration: float = 5.0       # rad/s^2
    max_jerk: float = 100.0             # rad/s^3
    settle_s: float = 3.0               # at most this long to come to rest after the chunk

    def __post_init__(self) -> None:
        for name in ('rate_hz', 'max_velocity', 'max_acceleration', 'max_jerk', 'settle_s'):
            if not getattr(self, name) > 0:
                raise ValueError(f'smoothing {name} must be > 0')
        if self.lookahead_s < 0:
            raise ValueError('smoothing lookahead_s must be >= 0')


@dataclass(frozen=True)
class JointMotion:
    """Positions, velocities, accelerations of the six joints, each (6,)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @staticmethod
    def at_rest(q: np.ndarray) -> JointMotion:
        q = np.asarray(q, dtype=np.float64)
        return JointMotion(q.copy(), np.zeros_like(q), np.zeros_like(q))


@dataclass(frozen=True)
class Trajectory:
    """Sampled trajectory: times from its start (T,) and motion (T, 6) each; ends at rest.

    ``start`` is the motion at t = 0, which is not a point of the message: the controller
    bridges from its own command to the first point, one step later.
    """

    start: JointMotion
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def published(self, first_point_s: float) -> tuple[np.ndarray, ...]:
        """(t, q, qd, qdd) of the points a controller is sent: those from ``first_point_s`` on
        (the controller bridges from its own command to the first), always the last one."""
        keep = self.t >= min(first_point_s, self.t[-1])
        return self.t[keep], self.q[keep], self.qd[keep], self.qdd[keep]

    def sample(self, t: float) -> JointMotion:
        """The commanded motion ``t`` s after the start (held at the end); linear between
        points, which at 50 Hz is well inside the controller's own interpolation error."""
        if t <= 0:
            return JointMotion(self.start.q.copy(), self.start.qd.copy(),
                               self.start.qdd.copy())
        if t >= self.t[-1]:
            return JointMotion.at_rest(self.q[-1])
        t_all = np.concatenate([[0.0], self.t])
        i = int(np.searchsorted(t_all, t))
        a = (t - t_all[i - 1]) / (t_all[i] - t_all[i - 1])

        def mix(start: np.ndarray, x: np.ndarray) -> np.ndarray:
            rows = np.concatenate([start[None], x])
            return (1 - a) * rows[i - 1] + a * rows[i]

        return JointMotion(mix(self.start.q, self.q), mix(self.start.qd, self.qd),
                           mix(self.start.qdd, self.qdd))


def _tidy(values: np.ndarray) -> list[float]:
    """Round float noise to exact zeros: ruckig fails on 1e-16 velocities at its target."""
    values = np.asarray(values, dtype=np.float64)
    return np.where(np.abs(values) < 1e-9, 0.0, values).tolist()


def smooth(reference_t: np.ndarray, reference_q: np.ndarray, start: JointMotion,
           config: SmoothingConfig) -> Trajectory:
    """Track the reference (times (R,) from now, positions (R, 6)) from ``start``.

    The first output point is one step (1 / rate_hz) after the start: the controller bridges
    to it from its own current command. Targets must already be inside the position limits.
    """
    dofs = reference_q.shape[1]
    dt = 1.0 / config.rate_hz
    otg = Ruckig(dofs, dt)
    inp, out = InputParameter(dofs), OutputParameter(dofs)
    inp.current_position = start.q.tolist()
    inp.current_velocity = _tidy(np.clip(start.qd, -config.max_velocity, config.max_velocity))
    inp.current_acceleration = _tidy(np.clip(start.qdd, -config.max_acceleration,
                                             config.max_acceleration))
    inp.max_velocity = [config.max_velocity] * dofs
    inp.max_acceleration = [config.max_acceleration] * dofs
    inp.max_jerk = [config.max_jerk] * dofs
    # Reference velocity by finite differences, held after the last point (then zero).
    ref_v = np.gradient(reference_q, reference_t, axis=0) if len(reference_t) > 1 else \
        np.zeros_like(reference_q)
    end = float(reference_t[-1])
    steps = int(np.ceil((end + config.settle_s) / dt))
    # The reference at every output step's look-ahead time, computed once (not per step).
    look = np.arange(1, steps + 1) * dt + config.lookahead_s
    tracking = look < end
    targets = np.stack([np.interp(look, reference_t, reference_q[:, j]) for j in range(dofs)], 1)
    # Reference velocities a little inside the limit: at exactly the limit ruckig has no margin
    # and was seen to fail (RuckigError "error in step 2") in closed loop.
    velocities = np.clip(np.stack([np.interp(look, reference_t, ref_v[:, j])
                                   for j in range(dofs)], 1),
                         -0.95 * config.max_velocity, 0.95 * config.max_velocity)
    targets[~tracking] = reference_q[-1]
    velocities[~tracking] = 0.0
    ts, qs, qds, qdds = [], [], [], []
    for k in range(steps):
        t = (k + 1) * dt
        target = targets[k]
        inp.target_position = target.tolist()
        inp.target_velocity = _tidy(velocities[k])
        inp.target_acceleration = [0.0] * dofs
        try:
            result = otg.update(inp, out)
        except (RuckigError, RuntimeError) as error:     # RuckigError is no RuntimeError
            raise SmoothingError(f'ruckig failed toward {np.round(target, 4)}: {error}') from None
        if result not in (Result.Working, Result.Finished):
            raise SmoothingError(f'ruckig failed ({result}) toward {np.round(target, 4)}')
        out.pass_to_input(inp)
        inp.current_velocity = _tidy(inp.current_velocity)
        inp.current_acceleration = _tidy(inp.current_acceleration)
        ts.append(t)
        qs.append(out.new_position)
        qds.append(out.new_velocity)
        qdds.append(out.new_acceleration)
        if not tracking[k] and result == Result.Finished:
            break
    q = np.array(qs)
    qd, qdd = np.array(qds), np.array(qdds)
    # Ending exactly at rest is what the controller requires of the last point.
    qd[-1] = 0.0
    qdd[-1] = 0.0
    return Trajectory(start, np.array(ts), q, qd, qdd)


def brake(start: JointMotion, config: SmoothingConfig) -> Trajectory:
    """Come to rest as fast as the limits allow from ``start`` (a hold while moving)."""
    dofs = start.q.shape[0]
    dt = 1.0 / config.rate_hz
    otg = Ruckig(dofs, dt)
    inp, out = InputParameter(dofs), OutputParameter(dofs)
    inp.control_interface = ControlInterface.Velocity
    inp.current_position = start.q.tolist()
    inp.current_velocity = _tidy(np.clip(start.qd, -config.max_velocity, config.max_velocity))
    inp.current_acceleration = _tidy(np.clip(start.qdd, -config.max_acceleration,
                                             config.max_acceleration))
    inp.target_velocity = [0.0] * dofs
    inp.target_acceleration = [0.0] * dofs
    inp.max_velocity = [config.max_velocity] * dofs
    inp.max_acceleration = [config.max_acceleration] * dofs
    inp.max_jerk = [config.max_jerk] * dofs
    ts, qs, qds, qdds = [], [], [], []
    for k in range(1, int(np.ceil(config.settle_s / dt)) + 1):
        result = otg.update(inp, out)
        out.pass_to_input(inp)
        ts.append(k * dt)
        qs.append(out.new_position)
        qds.append(out.new_velocity)
        qdds.append(out.new_acceleration)
        if result == Result.Finished:
            break
    qd, qdd = np.array(qds), np.array(qdds)
    qd[-1] = 0.0
    qdd[-1] = 0.0
    return Trajectory(start, np.array(ts), np.array(qs), qd, qdd)
