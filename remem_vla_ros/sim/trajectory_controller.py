# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Emulation of the UR ``scaled_joint_trajectory_controller`` as a ROS client sees it on Jazzy.

What is emulated (REFERENCE.md, UR5 section; ros2_controllers' joint_trajectory_controller):
- validation: the trajectory is rejected whole, and the running one continues, for wrong,
  missing, duplicate or unknown joint names, no points, vectors of the wrong size, effort
  fields, time_from_start not strictly increasing, a non-zero final velocity, a non-zero stamp
  whose trajectory ends in the past; and, beyond JTC, NaN/inf and anything that would cross the
  URDF position or (scaled) velocity limits, since a real UR protective-stops on those;
- replacement: a new trajectory replaces the running one; a zero stamp starts it now; the bridge
  into its first point starts from the last desired state (``interpolate_from_desired_state``,
  default) or from the measured state;
- interpolation by what the points carry (see splines.py); the last point is held.
The measured state lags the desired one by a fixed number of control cycles, so that bridging
from the measured state shows the same backward step ("sawtooth") as on the real robot.
"""
from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field
from enum import Enum
import math
from typing import Sequence

import numpy as np

from remem_vla_ros.sim.splines import PiecewiseTrajectory, Waypoint
from remem_vla_ros.sim.ur5_kinematics import JointLimits

# Sampled limit checks allow this much on top of the limit, for float round-off.
_LIMIT_TOLERANCE = 1e-6


class RejectReason(str, Enum):
    """Why a trajectory was rejected; the values are the diagnostics keys."""

    JOINT_NAMES = 'joint_names'
    EMPTY = 'empty'
    VECTOR_SIZE = 'vector_size'
    NOT_FINITE = 'not_finite'
    TIME_NOT_INCREASING = 'time_not_increasing'
    FINAL_VELOCITY = 'final_velocity'
    ENDS_IN_PAST = 'ends_in_past'
    POSITION_LIMIT = 'position_limit'
    VELOCITY_LIMIT = 'velocity_limit'


class TrajectoryRejected(ValueError):
    """A trajectory the controller refuses; the running one continues unchanged."""

    def __init__(self, reason: RejectReason, message: str) -> None:
        super().__init__(f'{reason.value}: {message}')
        self.reason = reason


@dataclass(frozen=True)
class TrajectoryPoint:
    """One point as a JointTrajectoryPoint carries it; empty sequences mean 'not given'."""

    time_from_start: float
    positions: Sequence[float]
    velocities: Sequence[float] = ()
    accelerations: Sequence[float] = ()
    effort: Sequence[float] = ()


@dataclass(frozen=True)
class TrajectoryCommand:
    """A JointTrajectory message in plain Python; stamp in seconds, 0 means start now."""

    joint_names: Sequence[str]
    points: Sequence[TrajectoryPoint]
    stamp: float = 0.0


@dataclass(frozen=True)
class TrajectoryControllerConfig:
    """Settings of the emulated controller."""

    control_period_s: float = 1.0 / 125.0
    interpolate_from_desired_state: bool = True
    velocity_scale: float = 1.0     # fraction of the URDF velocity limit allowed
    servo_delay_cycles: int = 2     # measured state = desired state this many cycles ago

    def __post_init__(self) -> None:
        if not self.control_period_s > 0:
            raise ValueError(f'control_period_s must be > 0, got {self.control_period_s}')
        if not 0 < self.velocity_scale <= 1:
            raise ValueError(f'velocity_scale must be in (0, 1], got {self.velocity_scale}')
        if self.servo_delay_cycles < 0:
            raise ValueError(f'servo_delay_cycles must be >= 0, got {self.servo_delay_cycles}')


@dataclass
class JointStateSample:
    """Positions, velocities and accelerations of the arm joints, each (J,)."""

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    def copy(self) -> JointStateSample:
        return JointStateSample(self.positions.copy(), self.velocities.copy(),
                                self.accelerations.copy())


@dataclass
class ControllerCounters:
    """What happened since start: the numbers /diagnostics reports."""

    accepted: int = 0
    rejected: Counter = field(default_factory=Counter)   # RejectReason.value -> count
    limit_violations: int = 0    # control cycles where the desired state had to be clamped

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


class TrajectoryController:
    """The pure JTC emulation: ``set_trajectory`` on a message, ``update`` every control cycle."""

    def __init__(self, config: TrajectoryControllerConfig, limits: JointLimits,
                 initial_positions: np.ndarray, joint_prefix: str = '') -> None:
        """Start at rest.

        :param config: controller settings.
        :param limits: URDF limits, in the controller's joint order.
        :param initial_positions: (J,) start positions, rad.
        :param joint_prefix: prepended to every joint name, as the UR driver's tf_prefix.
        """
        self.config = config
        self.limits = limits
        self.joint_names = tuple(joint_prefix + n for n in limits.names)
        self._max_velocity = limits.velocity * config.velocity_scale
        self.counters = ControllerCounters()
        self.reset(initial_positions)

    # -- state -------------------------------------------------------------------------------

    def reset(self, positions: np.ndarray) -> None:
        """Drop any trajectory and stand still at ``positions`` (desired = measured)."""
        positions = np.asarray(positions, dtype=float)
        self._check_position_limits(positions[None], 'reset positions')
        zero = np.zeros_like(positions)
        self._desired = JointStateSample(positions.copy(), zero, zero.copy())
        self._history = deque([self._desired.copy()],
                              maxlen=self.config.servo_delay_cycles + 1)
        self._trajectory: PiecewiseTrajectory | None = None
        self._last_update: float | None = None

    @property
    def desired(self) -> JointStateSample:
        return self._desired.copy()

    @property
    def measured(self) -> JointStateSample:
        """The state the robot reports: the desired state ``servo_delay_cycles`` cycles ago."""
        return self._history[0].copy()

    @property
    def active_trajectory(self) -> PiecewiseTrajectory | None:
        return self._trajectory

    def is_moving(self, now: float) -> bool:
        return self._trajectory is not None and now < self._trajectory.end_time

    # -- commands ----------------------------------------------------------------------------

    def set_trajectory(self, command: TrajectoryCommand, now: float) -> None:
        """Validate a trajectory and make it the running one.

        :param command: the trajectory as received.
        :param now: current time, s, on the clock that ``command.stamp`` uses.
        :raises TrajectoryRejected: with the reason; the running trajectory is left unchanged.
        """
        try:
            trajectory = self._plan(command, now)
        except TrajectoryRejected as exc:
            self.counters.rejected[exc.reason.value] += 1
            raise
        self._trajectory = trajectory
        self.counters.accepted += 1

    def update(self, now: float) -> JointStateSample:
        """Advance one control cycle to time ``now``; return the new measured state.

        The desired state is clamped to the position and velocity limits as a last line of
        defence (validation already refuses trajectories that cross them); a clamp is counted.
        """
        dt = self.config.control_period_s if self._last_update is None else now - self._last_update
        self._last_update = now
        if self._trajectory is not None:
            p, v, a = self._trajectory.sample(now)
            previous = self._desired.positions
            max_step = self._max_velocity * max(dt, 0.0) * (1 + 1e-3) + _LIMIT_TOLERANCE
            clamped = np.clip(p, self.limits.lower, self.limits.upper)
            clamped = np.clip(clamped, previous - max_step, previous + max_step)
            if not np.array_equal(clamped, p):
                self.counters.limit_violations += 1
            v = np.clip(v, -self._max_velocity, self._max_velocity)
            self._desired = JointStateSample(clamped, v, a)
        self._history.append(self._desired.copy())
        return self.measured

    # -- validation and planning ---------------------------------------------------------------

    def _plan(self, command: TrajectoryCommand, now: float) -> PiecewiseTrajectory:
        order = self._joint_order(command.joint_names)
        points = command.points
        if not points:
            raise TrajectoryRejected(RejectReason.EMPTY, 'trajectory has no points')
        n = len(self.joint_names)
        has_velocity = len(points[0].velocities) > 0
        has_acceleration = len(points[0].accelerations) > 0
        times = []
        for i, point in enumerate(points):
            self._check_sizes(i, point, n, has_velocity, has_acceleration)
            values = [point.time_from_start, *point.positions, *point.velocities,
                      *point.accelerations]
            if not all(math.isfinite(x) for x in values):
                raise TrajectoryRejected(RejectReason.NOT_FINITE, f'point {i} holds NaN or inf')
            times.append(float(point.time_from_start))
        if times[0] < 0:
            raise TrajectoryRejected(RejectReason.TIME_NOT_INCREASING,
                                     f'point 0 time_from_start {times[0]} is negative')
        for i in range(1, len(times)):
            if times[i] <= times[i - 1]:
                raise TrajectoryRejected(
                    RejectReason.TIME_NOT_INCREASING,
                    f'time_from_start of point {i} ({times[i]:.6f} s) is not after point '
                    f'{i - 1} ({times[i - 1]:.6f} s)')

        def reorder(values: Sequence[float]) -> np.ndarray:
            return np.asarray(values, dtype=float)[order]

        positions = np.stack([reorder(p.positions) for p in points])          # (M, J)
        velocities = np.stack([reorder(p.velocities) for p in points]) if has_velocity else None
        accels = np.stack([reorder(p.accelerations) for p in points]) if has_acceleration else None
        if velocities is not None and np.any(velocities[-1] != 0.0):
            raise TrajectoryRejected(RejectReason.FINAL_VELOCITY,
                                     'the last point has a non-zero velocity')
        start = command.stamp if command.stamp != 0.0 else now
        if start + times[-1] < now:
            raise TrajectoryRejected(
                RejectReason.ENDS_IN_PAST,
                f'stamp + last time_from_start ends {now - start - times[-1]:.3f} s in the past')
        self._check_position_limits(positions, 'waypoint')

        # The bridge starts now from the state JTC would take, then the points follow.
        origin = self._desired if self.config.interpolate_from_desired_state else self.measured
        waypoints = [Waypoint(now, origin.positions.copy(), origin.velocities.copy(),
                              origin.accelerations.copy())]
        for i in range(len(points)):
            t = start + times[i]
            waypoint = Waypoint(t, positions[i],
                                None if velocities is None else velocities[i],
                                None if accels is None else accels[i])
            if t > now:
                waypoints.append(waypoint)
            else:
                # A point due now or already passed replaces the bridge start: JTC jumps to it.
                # Any jump that matters is refused by the motion check below.
                waypoints[0] = Waypoint(now, waypoint.positions, waypoint.velocities,
                                        waypoint.accelerations)
        trajectory = PiecewiseTrajectory(waypoints)
        self._check_motion(trajectory, origin.positions, now)
        return trajectory

    def _joint_order(self, names: Sequence[str]) -> np.ndarray:
        """Index into the message's vectors for each of our joints."""
        names = list(names)
        unknown = [n for n in names if n not in self.joint_names]
        missing = [n for n in self.joint_names if n not in names]
        duplicate = sorted({n for n in names if names.count(n) > 1})
        if unknown or missing or duplicate:
            details = []
            if unknown:
                details.append(f'unknown {unknown}')
            if missing:
                details.append(f'missing {missing}')
            if duplicate:
                details.append(f'duplicated {duplicate}')
            raise TrajectoryRejected(RejectReason.JOINT_NAMES,
                                     'joint_names must name all six joints once: '
                                     + ', '.join(details))
        return np.array([names.index(n) for n in self.joint_names])

    @staticmethod
    def _check_sizes(i: int, point: TrajectoryPoint, n: int, has_velocity: bool,
                     has_acceleration: bool) -> None:
        def fail(what: str) -> None:
            raise TrajectoryRejected(RejectReason.VECTOR_SIZE, f'point {i}: {what}')

        if len(point.positions) != n:
            fail(f'{len(point.positions)} positions for {n} joints')
        if len(point.velocities) != (n if has_velocity else 0):
            fail(f'{len(point.velocities)} velocities; give {n} on every point or none')
        if len(point.accelerations) != (n if has_acceleration else 0):
            fail(f'{len(point.accelerations)} accelerations; give {n} on every point or none')
        if len(point.effort) != 0:
            fail('effort is not a command interface of this controller')

    def _check_position_limits(self, positions: np.ndarray, what: str) -> None:
        low = positions < self.limits.lower - _LIMIT_TOLERANCE
        high = positions > self.limits.upper + _LIMIT_TOLERANCE
        if np.any(low | high):
            row, joint = np.argwhere(low | high)[0]
            raise TrajectoryRejected(
                RejectReason.POSITION_LIMIT,
                f'{what} {row}: {self.joint_names[joint]} = {positions[row, joint]:.4f} rad is '
                f'outside [{self.limits.lower[joint]:.4f}, {self.limits.upper[joint]:.4f}]')

    def _check_motion(self, trajectory: PiecewiseTrajectory, current: np.ndarray,
                      now: float) -> None:
        """Sample the plan at the control rate (and at every waypoint) against the limits."""
        period = self.config.control_period_s
        grid = np.arange(now, trajectory.end_time, period)
        times = np.union1d(grid, [w.time for w in trajectory.waypoints])
        positions, velocities = trajectory.sample_many(times)
        self._check_position_limits(positions, 'sample')
        # The first cycle must also be reachable from where the arm is now (no jumps).
        first_step = np.abs(trajectory.sample(now + period)[0] - current) / period
        speeds = np.vstack([np.abs(velocities), first_step[None]])
        over = speeds > self._max_velocity * (1 + _LIMIT_TOLERANCE) + _LIMIT_TOLERANCE
        if np.any(over):
            row, joint = np.argwhere(over)[0]
            raise TrajectoryRejected(
                RejectReason.VELOCITY_LIMIT,
                f'{self.joint_names[joint]} would move at {speeds[row, joint]:.3f} rad/s, limit '
                f'{self._max_velocity[joint]:.3f} rad/s (URDF x velocity_scale)')
