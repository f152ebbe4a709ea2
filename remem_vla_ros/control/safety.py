# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Safety gates between the model and the robot. Each returns a reason to hold, or passes.

A robot must never receive an unsafe command because of bad input: stale sensors hold the arm
(and pause the episode clock); a non-finite model output holds; a chunk whose first target is
far from where the arm is commanded now is rejected (a jump the smoother would otherwise chase
at full speed); an arm far from its last command is planned from where it is measured;
targets outside the URDF limits are clamped and counted.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

# Targets are clamped this far inside the limits. A joint trajectory controller rejects a whole
# trajectory with any point beyond a limit (the mock arm, like ros2_control's JTC, allows
# 1e-6 rad), and a target exactly at the limit can end up a rounding error past it.
LIMIT_MARGIN_RAD = 1e-3
TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class SafetyConfig:
    camera_max_age_s: float = 0.2
    joint_states_max_age_s: float = 0.1
    max_start_deviation_rad: float = 0.3
    # Further than this from its last command the arm is not executing it (the controller
    # rejected it, a protective stop, a reset or an operator moved the arm): plan from the
    # measured joints. Below it the controller's bridge to the first point (0.1 s) absorbs the
    # difference within the UR5's velocity limits (3.15 rad/s): 0.2 rad there is 2 rad/s.
    max_tracking_error_rad: float = 0.2
    # The UR5 URDF's position limits (policy_node reads them from the URDF it is given).
    # Rounded (3.1416 for pi) they were 7e-6 rad wider than the arm's, and a chunk clamped to
    # them was rejected whole by the controller.
    lower: tuple[float, ...] = (-TWO_PI, -TWO_PI, -math.pi, -TWO_PI, -TWO_PI, -TWO_PI)
    upper: tuple[float, ...] = (TWO_PI, TWO_PI, math.pi, TWO_PI, TWO_PI, TWO_PI)


def stale_inputs(ages_s: dict[str, float], config: SafetyConfig) -> list[str]:
    """Names of the inputs older than their bound (``inf`` = never received)."""
    stale = []
    for name, age in ages_s.items():
        bound = config.joint_states_max_age_s if name == 'joint_states' else \
            config.camera_max_age_s
        if not age <= bound:
            stale.append(name)
    return stale


def non_finite(chunk: np.ndarray) -> bool:
    return not bool(np.all(np.isfinite(chunk)))


def start_deviation(first_target: np.ndarray, commanded: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(first_target) - np.asarray(commanded))))


def clamp_to_limits(q: np.ndarray, config: SafetyConfig) -> tuple[np.ndarray, int]:
    """(targets clamped to LIMIT_MARGIN_RAD inside the limits, how many values were
    outside that)."""
    lower = np.asarray(config.lower) + LIMIT_MARGIN_RAD
    upper = np.asarray(config.upper) - LIMIT_MARGIN_RAD
    outside = int(np.count_nonzero((q < lower) | (q > upper)))
    return np.clip(q, lower, upper), outside


def keep_within_limits(trajectory, config: SafetyConfig):
    """(the smoothed trajectory with every point inside the limits, how many values were
    clipped). Targets are inside already, but the jerk-limited smoother can carry the arm a
    few milliradians past a target it approaches fast (4 mrad past the elbow's pi - 1 mrad in
    a test); a clipped point rests there (zero velocity and acceleration), so the command
    stays consistent where it stops."""
    lower, upper = np.asarray(config.lower), np.asarray(config.upper)
    outside = (trajectory.q < lower) | (trajectory.q > upper)
    if not outside.any():
        return trajectory, 0
    return dataclasses.replace(
        trajectory, q=np.clip(trajectory.q, lower, upper),
        qd=np.where(outside, 0.0, trajectory.qd), qdd=np.where(outside, 0.0, trajectory.qdd)
    ), int(np.count_nonzero(outside))
