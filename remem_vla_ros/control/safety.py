# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Safety gates between the model and the robot. Each returns a reason to hold, or passes.

A robot must never receive an unsafe command because of bad input: stale sensors hold the arm
(and pause the episode clock); a non-finite model output holds; a chunk whose first target is
far from where the arm is commanded now is rejected (a jump the smoother would otherwise chase
at full speed); targets outside the URDF limits are clamped and counted.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SafetyConfig:
    camera_max_age_s: float = 0.2
    joint_states_max_age_s: float = 0.1
    max_start_deviation_rad: float = 0.3
    lower: tuple[float, ...] = (-6.2832, -6.2832, -3.1416, -6.2832, -6.2832, -6.2832)
    upper: tuple[float, ...] = (6.2832, 6.2832, 3.1416, 6.2832, 6.2832, 6.2832)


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
    """(clamped targets, how many values were outside the limits)."""
    lower, upper = np.asarray(config.lower), np.asarray(config.upper)
    outside = int(np.count_nonzero((q < lower) | (q > upper)))
    return np.clip(q, lower, upper), outside
