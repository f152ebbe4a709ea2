# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Perturbed demos: the expert knocked off its path at random moments, then steering back.

Without them every demo of one task option is the same trajectory: the scripted expert is
deterministic, so 40 spatial demos hold three distinct paths. A policy that drifts a
centimetre in closed loop is then somewhere no demo went, and nothing tells it the way back
(the compounding error of behaviour cloning). Perturbed demos show the way back: the DART idea
(Laskey et al. 2017, noise injected into the demonstrator) in a form a recording can hold.

bag2dataset's action is the next recorded joint state, so the label is whatever the arm did.
A perturbation therefore must not be noise the policy cannot predict: it is an offset added to
the expert's joint targets at one moment that then decays exponentially. From the frame after
it on, the recovery follows from the current state, so the chunks the policy learns from
perturbed demos lead back to the path.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


ATTEMPTS = 5     # a perturbed demo the expert fails is played this often before it counts


@dataclass(frozen=True)
class Perturbation:
    """How the expert is perturbed (``rate_hz=0``: never, the plain expert)."""

    rate_hz: float = 0.3         # perturbations per second (a Poisson process on the ticks)
    size_rad: float = 0.03       # standard deviation of one, per perturbed joint
    recover_s: float = 0.8       # time constant of the offset's decay back to the path
    joints: tuple[int, ...] = (0, 1, 2)    # base, shoulder, elbow: they move the tip

    def __post_init__(self) -> None:
        # 0.1 rad at once is 1 rad/s over the 0.1 s to the next trajectory point: the UR5's
        # limits (3.15 rad/s) leave room for the path's own speed and a few overlapping ones.
        if not (math.isfinite(self.rate_hz) and self.rate_hz >= 0):
            raise ValueError(f'perturbation rate must be >= 0 per second, got {self.rate_hz}')
        if not (math.isfinite(self.size_rad) and 0 <= self.size_rad <= 0.1):
            raise ValueError(f'perturbation size must be in [0, 0.1] rad, got {self.size_rad}')
        if not (math.isfinite(self.recover_s) and self.recover_s > 0):
            raise ValueError(f'perturbation recovery time must be > 0 s, got {self.recover_s}')
        if not self.joints or any(not 0 <= j < 6 for j in self.joints):
            raise ValueError(f'perturbed joints must be UR joint indices 0..5, got '
                             f'{self.joints}')


class Perturbations:
    """One episode's perturbations, drawn as the ticks come. ``offset(t)`` for any t at or
    after the latest tick is known then (it only decays), so a trajectory command sent at
    that tick may sample it ahead."""

    def __init__(self, perturbation: Perturbation, rng: np.random.Generator) -> None:
        self.perturbation = perturbation
        self.rng = rng
        self.times: list[float] = []
        self.sizes: list[np.ndarray] = []

    def tick(self, t: float, dt: float) -> None:
        """Maybe perturb at ``t`` (probability rate * dt)."""
        p = self.perturbation
        if p.rate_hz > 0 and self.rng.random() < p.rate_hz * dt:
            size = np.zeros(6)
            size[list(p.joints)] = self.rng.normal(0.0, p.size_rad, len(p.joints))
            self.times.append(t)
            self.sizes.append(size)

    def offset(self, t: float) -> np.ndarray:
        """(6,) rad added to the expert's joint targets at time t."""
        total = np.zeros(6)
        for t0, size in zip(self.times, self.sizes):
            if t >= t0:
                total += size * math.exp(-(t - t0) / self.perturbation.recover_s)
        return total
