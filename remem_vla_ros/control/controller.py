# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""One control tick of policy_node, without ROS: inputs -> gates -> model -> gates -> trajectory.

    enabled? -- no --> hold (nothing published; a moving arm gets one braking trajectory)
    inputs fresh? -- no --> hold, the model does not run: the episode clock pauses
    model chunk (K, 7) --> finite? -- no --> hold, the tick's memory update is rolled back
    still executing a chunk younger than execute_ticks? -- yes --> keep it (the model ran:
        memory saw the frame), gripper from that chunk's row for this tick
    the chunk on the observation's clock: actions at their times after the observation (the
        frames' age and the forward pass took some), a relative chunk anchored at the command
        then
    first target near the commanded state? -- no --> reject the chunk, hold
    clamp targets to the URDF limits (counted) --> ruckig from the last commanded state (from
        the measured joints when the arm is far from that command: it is not executing it)
    --> trajectory (ends at rest) + gripper command (hysteresis, only on change)

The model is injected (``infer``/``rollback``), so every gate is tested with fakes.
"""
from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from remem_vla_ros.control.gripper import GripperCommander
from remem_vla_ros.control.safety import (SafetyConfig, clamp_to_limits, keep_within_limits,
                                          non_finite, stale_inputs, start_deviation)
from remem_vla_ros.control.smoothing import (JointMotion, SmoothingConfig, SmoothingError,
                                             Trajectory, brake, smooth)


# A chunk's actions due sooner than this after the trajectory starts are dropped (the start
# state bridges to the next): the late part of a chunk is in the past by then.
MIN_AHEAD_S = 1e-3
PHASE_STREAM = 52      # the episode seed's random stream that draws a schedule phase


def drawn_schedule_shift(seed: int, execute_ticks: int) -> int:
    """A schedule shift for ``PolicyController.shift_schedule`` drawn from an episode's seed,
    0 to execute_ticks - 1 (its own stream: the same episode, the same phase). Fast-mode
    evaluation and policy_node (``draw_schedule_phase``) draw it alike, so the two modes run
    an episode on the same schedule."""
    return int(np.random.default_rng([seed, PHASE_STREAM]).integers(execute_ticks))


@dataclass(frozen=True)
class ControllerConfig:
    fps: float = 10.0                 # the checkpoint's frame clock = the tick rate
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    smoothing: SmoothingConfig = field(default_factory=SmoothingConfig)
    gripper_threshold: float = 0.5
    gripper_hysteresis: float = 0.2
    gripper_min_hold_s: float = 0.5   # no gripper change sooner than this after the last
    # Ticks each executed chunk is followed before the next one replaces it (Diffusion
    # Policy's action horizon). 1 = replan every tick. The model still runs every tick, so
    # memory sees every frame; only the command waits.
    execute_ticks: int = 1
    # A relative-frame checkpoint's chunk is its joints' motion added to the measured joints
    # (set from the checkpoint: PolicyConfig.shifted_joints, 0 for absolute chunks). The
    # arm's controller runs behind its command by about velocity x its lag, so a chunk
    # anchored at the measured joints every tick asks for less than the demo's motion: with
    # one-tick replanning the fingertip covered 76-78 % of the expert's path in the first 2 s
    # (BENCHMARKS.md, fifth attempt). rebase_relative moves those joints' anchor to the
    # commanded position; in steady tracking the command leads the measured joints by the
    # same lag in the demos.
    relative_joints: int = 0
    rebase_relative: bool = True
    # Keep the chunk on the observation's clock when the model's time (``clock``) or the
    # observation's (TickInputs.observed_at) is known: actions at their times after the
    # observation, a relative chunk anchored at the command then. False: as if observed when
    # the trajectory starts.
    compensate_latency: bool = True

    def __post_init__(self) -> None:
        if self.execute_ticks < 1:
            raise ValueError(f'execute_ticks must be >= 1, got {self.execute_ticks}')
        if not 0 <= self.relative_joints <= 6:
            raise ValueError(f'relative_joints must be in [0, 6], got {self.relative_joints}')


@dataclass
class TickInputs:
    now: float                                  # s, a monotonic clock
    images: dict[str, np.ndarray]               # camera -> RGB uint8, empty if none yet
    ages_s: dict[str, float]                    # camera names and 'joint_states' -> age
    joint_positions: np.ndarray | None          # (6,) measured
    state: np.ndarray | None = None             # (7,) model input when it uses proprioception
    # When what the observation shows happened, on ``now``'s clock, and the measured joints
    # then (policy_node: the frames' capture stamps, the joint state paired with them). None:
    # at ``now``, the joints ``joint_positions``.
    observed_at: float | None = None
    observed_positions: np.ndarray | None = None


@dataclass
class TickResult:
    trajectory: Trajectory | None = None        # publish this (may be a braking one)
    trajectory_start: float | None = None       # its t = 0 on the controller's clock
    gripper: float | None = None                # publish this command
    hold: str | None = None                     # why nothing new was executed
    chunk: np.ndarray | None = None
    pop: np.ndarray | None = None
    forward_ms: float = 0.0
    ddim_ms: float = 0.0
    smoothing_ms: float = 0.0


@dataclass
class _Commanded:
    trajectory: Trajectory
    start: float
    chunk: np.ndarray | None = None     # the chunk it executes (None: a brake)
    ticks: int = 0                      # ticks since it was published
    follow_ticks: int = 1               # ticks it is followed (execute_ticks but for a shift)


class PolicyController:

    def __init__(self, config: ControllerConfig, infer: Callable, rollback: Callable[[], None],
                 clock: Callable[[], float] | None = None) -> None:
        """:param clock: monotonic seconds, read after the model has run: the new trajectory
            must start from where the arm is commanded when it is published, not where it was
            when the tick began (the forward pass takes tens of ms, and at 1 rad/s a 50 ms
            stale start asks the controller for a backward jump). None: use ``inputs.now``.
        """
        self.config = config
        self.infer = infer
        self.rollback = rollback
        self.clock = clock
        self.enabled = False
        self.commanded: _Commanded | None = None
        self.braking = False             # the commanded trajectory is a hold's brake
        self.gripper = GripperCommander(config.gripper_threshold, config.gripper_hysteresis,
                                        config.gripper_min_hold_s, config.fps)
        self.counters: Counter[str] = Counter()
        self.measured: np.ndarray | None = None     # the last tick's, if fresh
        self._phase_ticks = 0                       # see shift_schedule

    def shift_schedule(self, ticks: int) -> None:
        """Follow the next executed chunk ``ticks`` ticks fewer than execute_ticks, once: the
        phase of the re-plan schedule against what the chunks do. A simulated episode is
        deterministic, so with every schedule starting at the episode's first tick the
        re-plans fall at the same moments of a policy's first decision in every episode, and
        elsewhere at later ones: a policy without memory told its first push from its third
        by that and beat chance (BENCHMARKS.md, forty-third attempt). Evaluation draws the
        phase per episode."""
        if not 0 <= ticks < self.config.execute_ticks:
            raise ValueError(f'a schedule shift must be in [0, execute_ticks '
                             f'{self.config.execute_ticks}), got {ticks}')
        self._phase_ticks = ticks

    def commanded_motion(self, now: float, measured: np.ndarray | None, count: bool = True
                         ) -> JointMotion | None:
        """Where the last published trajectory has the arm now (at rest at its end); at rest
        at the measured positions when nothing was published yet, or when the arm is further
        than ``max_tracking_error_rad`` from that command. Then it is not executing it (the
        controller rejected it, a protective stop, an episode reset sent the arm home), and a
        plan from the command would ask the controller for a jump, which it rejects too: one
        lost command would lose every later one."""
        if self.commanded is not None:
            motion = self.commanded.trajectory.sample(now - self.commanded.start)
            if measured is None or np.max(np.abs(motion.q - np.asarray(measured))) <= \
                    self.config.safety.max_tracking_error_rad:
                return motion
            self.counters['tracking_lost'] += count
        return None if measured is None else JointMotion.at_rest(measured)

    def _moving(self, now: float) -> bool:
        c = self.commanded
        return c is not None and now - c.start < c.trajectory.duration

    def hold(self, now: float, reason: str) -> TickResult:
        """Stop executing; a moving arm gets one braking trajectory, a resting or already
        braking one nothing."""
        self.counters[f'hold.{reason.split(":")[0]}'] += 1
        if not self._moving(now) or self.braking:
            return TickResult(hold=reason)
        trajectory = brake(self.commanded_motion(now, self.measured), self.config.smoothing)
        self.commanded = _Commanded(trajectory, now)
        self.braking = True
        return TickResult(trajectory=trajectory, trajectory_start=now, hold=reason)

    def tick(self, inputs: TickInputs, want_pop: bool = False) -> TickResult:
        now = inputs.now
        # Only a fresh reading may overrule the command: a stale one is where the arm was.
        fresh = inputs.ages_s.get('joint_states', math.inf) <= \
            self.config.safety.joint_states_max_age_s
        self.measured = None if inputs.joint_positions is None or not fresh else \
            np.asarray(inputs.joint_positions, dtype=np.float64)
        if not self.enabled:
            return self.hold(now, 'disabled')
        stale = stale_inputs(inputs.ages_s, self.config.safety)
        if stale or inputs.joint_positions is None:
            for name in stale:
                self.counters[f'stale.{name}'] += 1
            return self.hold(now, 'stale:' + ','.join(stale or ['joint_states']))
        out = self.infer(inputs.images, inputs.state, want_pop)
        chunk = out.chunk
        result = TickResult(chunk=chunk, pop=out.pop, forward_ms=out.forward_ms,
                            ddim_ms=out.ddim_ms)
        if non_finite(chunk):
            self.rollback()
            held = self.hold(now, 'non_finite')
            held.chunk = chunk
            return held
        if self._count_followed_tick():
            return self._follow(result, now)
        observed = now if inputs.observed_at is None else min(inputs.observed_at, now)
        observed_q = inputs.joint_positions if inputs.observed_positions is None else \
            inputs.observed_positions
        if self.clock is not None:
            now = self.clock()
        # The chunk was decided on what the tick observed: its action k is the state (k + 1) /
        # fps after that, and a relative chunk's motion counts from the command then. The
        # trajectory starts `late` s after it (the frames' age and the forward pass, on a real
        # clock), so it keeps those times and that anchor: started as if observed now, every
        # chunk ran `late` behind and a relative one overshot by the command's motion
        # meanwhile (measured: the press missed, BENCHMARKS.md fourteenth attempt).
        late = max(now - observed, 0.0) if self.config.compensate_latency else 0.0
        start = self.commanded_motion(now, inputs.joint_positions)
        anchor = self.commanded_motion(observed, observed_q, count=False).q if late else start.q
        action_t = (np.arange(len(chunk)) + 1) / self.config.fps - late
        ahead = action_t > MIN_AHEAD_S
        if not ahead.any():
            held = self.hold(now, f'late:{late:.3f}s')
            held.chunk = chunk
            return held
        targets, outside = clamp_to_limits(
            self._anchored(chunk[ahead, :6], anchor, observed_q if late else
                           inputs.joint_positions), self.config.safety)
        self.counters['clamped'] += outside
        deviation = start_deviation(targets[0], start.q)
        if deviation > self.config.safety.max_start_deviation_rad:
            self.counters['rejected_chunks'] += 1
            held = self.hold(now, f'start_deviation:{deviation:.3f}rad')
            held.chunk = chunk
            return held
        began = time.perf_counter()
        # Action k is the state one frame after it (bag2dataset: action at t = state at t+1).
        reference_t = np.concatenate([[0.0], action_t[ahead]])
        reference_q = np.concatenate([start.q[None], targets])
        try:
            trajectory = smooth(reference_t, reference_q, start, self.config.smoothing)
        except SmoothingError:
            held = self.hold(now, 'smoothing_failed')
            held.chunk = chunk
            return held
        trajectory, clipped = keep_within_limits(trajectory, self.config.safety)
        self.counters['clamped'] += clipped
        result.smoothing_ms = (time.perf_counter() - began) * 1e3
        self.commanded = _Commanded(trajectory, now, chunk,
                                    follow_ticks=self.config.execute_ticks - self._phase_ticks)
        self._phase_ticks = 0
        self.braking = False
        result.trajectory = trajectory
        result.trajectory_start = now
        result.gripper = self._command_gripper(chunk, 0, now)
        self.counters['executed'] += 1
        return result

    def _anchored(self, joints: np.ndarray, commanded: np.ndarray, measured: np.ndarray
                  ) -> np.ndarray:
        """The chunk's joint targets, a relative chunk re-based from the measured joints to
        the commanded position (see ControllerConfig.rebase_relative)."""
        n = self.config.relative_joints
        if not (n and self.config.rebase_relative):
            return joints
        rebased = joints.copy()
        rebased[:, :n] += (np.asarray(commanded) - np.asarray(measured))[:n]
        return rebased

    def _count_followed_tick(self) -> bool:
        """Count this tick against the executed chunk; True while it is still followed (within
        its follow_ticks and its length, and not braked)."""
        c = self.commanded
        if c is None or c.chunk is None or self.braking:
            return False
        c.ticks += 1
        return c.ticks < c.follow_ticks and c.ticks < len(c.chunk)

    def _follow(self, result: TickResult, now: float) -> TickResult:
        """Keep executing the commanded chunk; its row for this tick sets the gripper."""
        c = self.commanded
        result.gripper = self._command_gripper(c.chunk, c.ticks, now)
        self.counters['followed'] += 1
        return result

    def _command_gripper(self, chunk: np.ndarray, row: int, now: float) -> float | None:
        if chunk.shape[1] <= 6:
            return None
        return self.gripper.update(float(chunk[row, 6]), now, chunk[row + 1:, 6])

    def reset(self) -> None:
        """A new episode: the gripper's state is unknown again; the arm keeps its command, but
        the next tick replans (the old chunk was decided by the old episode's memory)."""
        self.gripper.reset()
        self._phase_ticks = 0           # an unused shift was the old episode's
        if self.commanded is not None:
            self.commanded.chunk = None
