# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""policy_node's tick without ROS: smoothing within limits and continuous, every safety gate."""
from types import SimpleNamespace

import numpy as np
import pytest

from remem_vla_ros.control.controller import (ControllerConfig, PolicyController, TickInputs,
                                              drawn_schedule_shift)
from remem_vla_ros.control.gripper import GripperCommander
from remem_vla_ros.control.smoothing import JointMotion, SmoothingConfig, brake, smooth

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
LIMITS = SmoothingConfig(max_velocity=1.0, max_acceleration=2.0, max_jerk=20.0)


def check_limits(trajectory, config=LIMITS, start=None):
    dt = np.diff(np.concatenate([[0.0], trajectory.t]))
    assert np.all(dt > 0)                                    # strictly increasing times
    assert np.abs(trajectory.qd).max() <= config.max_velocity + 1e-6
    assert np.abs(trajectory.qdd).max() <= config.max_acceleration + 1e-6
    # Velocities are consistent with positions (what the controller will interpolate).
    q = np.concatenate([start.q[None], trajectory.q]) if start else trajectory.q
    v = np.diff(q, axis=0) / dt[-len(q) + 1:, None]
    assert np.abs(v).max() <= config.max_velocity + 1e-3
    assert np.all(trajectory.qd[-1] == 0) and np.all(trajectory.qdd[-1] == 0)   # at rest


def test_smoothing_tracks_the_chunk_within_limits_and_ends_at_rest():
    t = np.arange(31) / 10.0
    reference = HOME + 0.4 * np.sin(t)[:, None] * np.linspace(0.5, 1, 6)
    start = JointMotion.at_rest(HOME)
    trajectory = smooth(t, reference, start, LIMITS)
    check_limits(trajectory, start=start)
    np.testing.assert_allclose(trajectory.q[-1], reference[-1], atol=1e-6)
    mid = trajectory.sample(1.5).q
    assert np.abs(mid - reference[15]).max() < 0.06       # tracking error while moving


def test_brake_stops_within_limits():
    moving = JointMotion(HOME, np.full(6, 0.8), np.zeros(6))
    trajectory = brake(moving, LIMITS)
    check_limits(trajectory)
    assert trajectory.duration < 1.5


class FakeModel:
    """Chunks that walk away from home; a test can poison the next one."""

    def __init__(self):
        self.calls = 0
        self.rollbacks = 0
        self.next = None

    def infer(self, images, state, want_pop):
        self.calls += 1
        k = np.arange(30)[:, None] + self.calls
        chunk = np.concatenate([HOME + 0.01 * k * np.ones(6), np.full((30, 1), 1.0)], 1)
        if self.next is not None:
            chunk, self.next = self.next(chunk), None
        return SimpleNamespace(chunk=chunk, pop=None, forward_ms=1.0, ddim_ms=0.5)

    def rollback(self):
        self.rollbacks += 1


def make(execute_ticks=1, relative_joints=0, rebase_relative=True, clock=None,
         compensate_latency=True, **safety):
    from remem_vla_ros.control.safety import SafetyConfig
    model = FakeModel()
    controller = PolicyController(ControllerConfig(safety=SafetyConfig(**safety),
                                                   smoothing=LIMITS, execute_ticks=execute_ticks,
                                                   relative_joints=relative_joints,
                                                   rebase_relative=rebase_relative,
                                                   compensate_latency=compensate_latency),
                                  model.infer, model.rollback, clock)
    controller.enabled = True
    return controller, model


def inputs(now, camera_age=0.01, joints=HOME):
    return TickInputs(now=now, images={'wrist': None}, ages_s={'wrist': camera_age,
                                                               'joint_states': 0.01},
                      joint_positions=joints)


def test_consecutive_ticks_are_continuous_and_within_limits():
    controller, _ = make()
    previous = None
    for k in range(12):
        now = k * 0.1
        result = controller.tick(inputs(now))
        assert result.hold is None and result.trajectory is not None
        trajectory = result.trajectory
        check_limits(trajectory, start=trajectory.start)
        if previous is not None:
            old, old_now = previous
            # The new trajectory starts exactly where the old one had the arm at the switch,
            # velocity and acceleration included, and its first point is one step away.
            expected = old.sample(now - old_now)
            np.testing.assert_allclose(trajectory.start.q, expected.q, atol=1e-12)
            np.testing.assert_allclose(trajectory.start.qd, expected.qd, atol=1e-12)
            step = np.abs(trajectory.q[0] - expected.q).max()
            assert step <= LIMITS.max_velocity / LIMITS.rate_hz + 1e-6
        previous = (trajectory, now)


@pytest.mark.parametrize('relative_joints, rebase, rebased', [
    (6, True, True), (6, False, False), (0, True, False)])
def test_a_relative_chunk_is_rebased_at_the_commanded_position(relative_joints, rebase,
                                                               rebased):
    """The arm lags its command: measured at HOME while commanded ahead. A relative chunk's
    joint motion then starts from the commanded position; an absolute chunk is left alone."""
    controller, model = make(relative_joints=relative_joints, rebase_relative=rebase)
    controller.tick(inputs(0.0))
    commanded = controller.commanded_motion(0.3, HOME).q
    assert np.abs(commanded - HOME).min() > 0.005         # it had moved on by then
    result = controller.tick(inputs(0.3, joints=HOME))    # the measured joints lag behind
    chunk = result.chunk[:, :6]
    expected = chunk + (commanded - HOME) if rebased else chunk
    np.testing.assert_allclose(result.trajectory.q[-1], expected[-1], atol=1e-6)


class LateClock:
    """The controller's clock read after the model: ``late`` s after the tick's observation."""

    def __init__(self, late):
        self.late, self.observed = late, 0.0

    def __call__(self):
        return self.observed + self.late


def spy_on_smoothing(monkeypatch):
    """The references the controller hands to ruckig, as (times, positions)."""
    from remem_vla_ros.control import controller as module
    references = []

    def spy(reference_t, reference_q, start, config):
        references.append((reference_t.copy(), reference_q.copy()))
        return smooth(reference_t, reference_q, start, config)
    monkeypatch.setattr(module, 'smooth', spy)
    return references


@pytest.mark.parametrize('compensate', [True, False])
def test_a_late_chunk_keeps_the_observations_clock_and_anchor(monkeypatch, compensate):
    """The forward pass ends 60 ms after the observation. Compensated, action k stays due (k +
    1) / fps after the observation, so 60 ms less after the trajectory's start, and a
    relative chunk counts from the command at the observation. Uncompensated, the chunk runs
    60 ms late and from the command 60 ms on, further along its motion."""
    late = 0.06
    clock = LateClock(late)
    references = spy_on_smoothing(monkeypatch)
    controller, model = make(relative_joints=6, clock=clock, compensate_latency=compensate)
    controller.tick(inputs(0.0))
    clock.observed = 0.3
    at_observation = controller.commanded_motion(0.3, HOME).q
    at_start = controller.commanded_motion(0.3 + late, HOME).q
    assert np.abs(at_start - at_observation).min() > 1e-3       # the arm moved meanwhile
    result = controller.tick(inputs(0.3, joints=HOME))
    reference_t, reference_q = references[-1]
    shift = late if compensate else 0.0
    np.testing.assert_allclose(reference_t[1:], (np.arange(30) + 1) / 10.0 - shift, atol=1e-12)
    anchor = at_observation if compensate else at_start
    np.testing.assert_allclose(reference_q[1:], result.chunk[:, :6] + (anchor - HOME),
                               atol=1e-9)
    # The trajectory starts where the arm is commanded when it is published, either way, and
    # says when that is (policy_node's stamp with smoothing.stamp_trajectories).
    np.testing.assert_allclose(result.trajectory.start.q, at_start, atol=1e-12)
    assert result.trajectory_start == pytest.approx(0.3 + late)


def test_a_chunk_keeps_the_frames_capture_clock_and_the_joints_paired_with_them(monkeypatch):
    """The frames were captured 30 ms before the tick and the forward pass took 60 ms: action
    k is due (k + 1) / fps after the capture, 90 ms less after the trajectory's start, and a
    relative chunk counts from the command at the capture, re-based from the joints measured
    then (not the newer ones the tick also has)."""
    capture_age, late = 0.03, 0.06
    clock = LateClock(late)
    references = spy_on_smoothing(monkeypatch)
    controller, model = make(relative_joints=6, clock=clock)
    controller.tick(inputs(0.0))
    clock.observed = 0.3
    captured = 0.3 - capture_age
    at_capture = controller.commanded_motion(captured, HOME).q
    measured_then = HOME + 0.004
    tick = inputs(0.3, joints=HOME)
    tick.observed_at, tick.observed_positions = captured, measured_then
    result = controller.tick(tick)
    reference_t, reference_q = references[-1]
    np.testing.assert_allclose(reference_t[1:], (np.arange(30) + 1) / 10.0 - capture_age - late,
                               atol=1e-12)
    np.testing.assert_allclose(reference_q[1:], result.chunk[:, :6] + (at_capture - measured_then),
                               atol=1e-9)
    np.testing.assert_allclose(result.trajectory.start.q,
                               controller.commanded_motion(0.3 + late, HOME).q, atol=1e-12)


def test_an_observation_stamped_after_the_tick_counts_as_at_the_tick(monkeypatch):
    """A capture stamp ahead of the tick (clocks out of step) must not move actions later."""
    references = spy_on_smoothing(monkeypatch)
    controller, _ = make(clock=LateClock(0.06))
    tick = inputs(0.0)
    tick.observed_at = 0.5
    controller.tick(tick)
    np.testing.assert_allclose(references[-1][0][1:], (np.arange(30) + 1) / 10.0 - 0.06,
                               atol=1e-12)


def test_actions_already_past_are_dropped_and_a_chunk_all_past_holds(monkeypatch):
    references = spy_on_smoothing(monkeypatch)
    controller, _ = make(clock=LateClock(0.25))
    result = controller.tick(inputs(0.0))
    reference_t, _ = references[-1]
    assert result.hold is None and len(reference_t) == 1 + 28       # actions 0.1, 0.2 gone
    np.testing.assert_allclose(reference_t[1], 0.3 - 0.25)
    clock = LateClock(3.5)             # longer than the 3 s chunk: nothing of it is left
    clock.observed = 0.4
    controller.clock = clock
    held = controller.tick(inputs(0.4))
    assert held.hold.startswith('late') and controller.counters['hold.late'] == 1
    assert len(references) == 1


def test_disabled_publishes_nothing():
    controller, model = make()
    controller.enabled = False
    result = controller.tick(inputs(0.0))
    assert result.trajectory is None and result.hold == 'disabled' and model.calls == 0


def test_stale_camera_holds_without_running_the_model():
    controller, model = make()
    controller.tick(inputs(0.0))
    calls = model.calls
    result = controller.tick(inputs(0.1, camera_age=5.0))
    assert result.hold.startswith('stale:wrist') and model.calls == calls
    assert result.trajectory is not None          # moving: one braking trajectory
    assert np.all(result.trajectory.qd[-1] == 0)
    assert controller.tick(inputs(0.2, camera_age=5.0)).trajectory is None   # only one
    again = controller.tick(inputs(3.0, camera_age=float('inf')))
    assert again.trajectory is None               # at rest: nothing more
    assert controller.counters['stale.wrist'] == 3


def test_non_finite_output_holds_and_rolls_back_memory():
    controller, model = make()
    model.next = lambda chunk: np.where(np.arange(7) == 2, np.nan, chunk)
    result = controller.tick(inputs(0.0))
    assert result.hold == 'non_finite' and result.trajectory is None
    assert model.rollbacks == 1


def test_a_far_first_target_is_rejected():
    controller, model = make(max_start_deviation_rad=0.3)
    model.next = lambda chunk: chunk + np.array([0.5, 0, 0, 0, 0, 0, 0])
    result = controller.tick(inputs(0.0))
    assert result.hold.startswith('start_deviation') and result.trajectory is None
    assert controller.counters['rejected_chunks'] == 1


def test_out_of_limit_targets_are_clamped_and_counted():
    controller, model = make(upper=tuple(HOME + 0.05), max_start_deviation_rad=1.0)
    result = controller.tick(inputs(0.0))
    assert result.trajectory.q.max(0).max() <= (HOME + 0.05).max() + 1e-9
    assert np.all(result.trajectory.q <= HOME + 0.05 + 1e-9)
    assert controller.counters['clamped'] > 0


def test_targets_at_the_urdf_limit_stay_inside_it():
    """A chunk that asks for the elbow past pi (a policy scored this in fast mode, and the
    controller rejected the whole trajectory) is published strictly inside the limits, which
    by default are the UR5 URDF's own."""
    from remem_vla_ros.control.safety import LIMIT_MARGIN_RAD, SafetyConfig
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    limits = UR5Kinematics().limits
    np.testing.assert_allclose(SafetyConfig().upper, limits.upper, rtol=0, atol=1e-12)
    np.testing.assert_allclose(SafetyConfig().lower, limits.lower, rtol=0, atol=1e-12)
    controller, model = make(max_start_deviation_rad=10.0)
    elbow_to = np.linspace(HOME[2], 3.3, 30)[:, None]
    model.next = lambda chunk: np.concatenate([chunk[:, :2], elbow_to, chunk[:, 3:]], 1)
    result = controller.tick(inputs(0.0))
    # The smoother carried it past the clamped target (pi - LIMIT_MARGIN_RAD), not past pi.
    assert result.trajectory.q[:, 2].max() <= limits.upper[2]
    assert result.trajectory.q[:, 2].max() > limits.upper[2] - LIMIT_MARGIN_RAD
    assert controller.counters['clamped'] > 0
    # Where a point was held at the limit it rests there.
    at_limit = result.trajectory.q[:, 2] == limits.upper[2]
    assert np.all(result.trajectory.qd[at_limit, 2] == 0)


def test_gripper_command_only_on_change_with_hysteresis():
    g = GripperCommander(0.5, 0.2)
    assert [g.update(v) for v in (0.9, 0.8, 0.45, 0.39, 0.5, 0.61)] == [1.0, None, None, 0.0,
                                                                       None, 1.0]


def test_a_gripper_change_is_held_at_least_min_hold():
    g = GripperCommander(0.5, 0.2, min_hold_s=0.5)
    ticks = [(0.0, 0.1), (0.1, 0.9), (0.2, 0.1), (0.5, 0.1), (0.6, 0.1), (0.7, 0.9)]
    assert [g.update(v, t) for t, v in ticks] == [0.0, 1.0, None, None, 0.0, None]
    g.reset()                                    # a new episode: no hold carried over
    assert g.update(0.9, 0.75) == 1.0


def test_a_gripper_change_the_chunk_reverts_within_min_hold_is_not_taken():
    """Measured in a spatial episode: closed at the grasp, the next chunk said "open for four
    frames, then close" (0.05 0.06 0.08 0.24 0.91 ...) and, read row by row, reopened it."""
    g = GripperCommander(0.5, 0.2, min_hold_s=0.5, fps=10.0)
    assert g.update(0.9, 0.0) == 1.0
    assert g.update(0.05, 1.0, ahead=[0.06, 0.08, 0.24, 0.91, 1.0]) is None   # a blip
    assert g.closed
    assert g.update(0.05, 1.1, ahead=[0.06, 0.08, 0.24, 0.2, 0.91]) == 0.0    # kept 0.5 s


@pytest.mark.parametrize('reason', ['stale', 'disabled'])
def test_holding_never_commands_a_jump(reason):
    controller, _ = make()
    controller.tick(inputs(0.0))
    if reason == 'disabled':
        controller.enabled = False
    result = controller.tick(inputs(0.05, camera_age=9.0 if reason == 'stale' else 0.0))
    # The braking trajectory starts from the motion the arm was commanded at that moment.
    assert np.abs(result.trajectory.q[0] - result.trajectory.start.q).max() < 0.05
    assert result.trajectory_start == 0.05


def test_a_ruckig_failure_holds_instead_of_raising(monkeypatch):
    """ruckig raises RuckigError (not a RuntimeError) on some inputs; the tick must hold, as
    for any other smoothing failure, and command nothing new."""
    import ruckig

    from remem_vla_ros.control import smoothing

    class Failing(ruckig.Ruckig):
        def update(self, inp, out):
            raise ruckig.RuckigError('error in step 2 in dof: 3')

    controller, model = make()
    monkeypatch.setattr(smoothing, 'Ruckig', Failing)
    result = controller.tick(inputs(0.0))
    assert result.hold == 'smoothing_failed' and result.trajectory is None
    assert controller.counters['hold.smoothing_failed'] == 1


def test_execute_ticks_follows_a_chunk_while_the_model_sees_every_frame():
    controller, model = make(execute_ticks=4)
    published = [controller.tick(inputs(k * 0.1)).trajectory is not None for k in range(9)]
    assert published == [True, False, False, False, True, False, False, False, True]
    assert model.calls == 9                          # memory saw every frame
    assert controller.counters['followed'] == 6 and controller.counters['executed'] == 3


@pytest.mark.parametrize('shift', [0, 3])
def test_a_schedule_shift_replans_the_next_chunk_sooner_once(shift):
    controller, model = make(execute_ticks=4)
    controller.shift_schedule(shift)
    published = [controller.tick(inputs(k * 0.1)).trajectory is not None for k in range(7)]
    first = 4 - shift
    assert published == [k in (0, first, first + 4) for k in range(7)]
    assert model.calls == 7


def test_a_shifted_chunk_still_sets_the_gripper_from_its_own_rows():
    controller, model = make(execute_ticks=5)
    controller.shift_schedule(2)
    model.next = lambda chunk: np.c_[chunk[:, :6], np.r_[np.zeros(2), np.ones(28)]]
    commands = [controller.tick(inputs(k * 0.1)).gripper for k in range(3)]
    assert commands == [0.0, None, 1.0]           # row 2 at the chunk's third tick


def test_a_drawn_schedule_shift_is_the_seeds_and_a_reset_drops_an_unused_one():
    draws = [drawn_schedule_shift(seed, 15) for seed in range(60)]
    assert all(0 <= d < 15 for d in draws) and len(set(draws)) >= 10
    assert draws == [drawn_schedule_shift(seed, 15) for seed in range(60)]
    controller, model = make(execute_ticks=4)
    controller.shift_schedule(3)
    controller.reset()                  # the episode ended before its first chunk
    published = [controller.tick(inputs(k * 0.1)).trajectory is not None for k in range(5)]
    assert published == [True, False, False, False, True]


@pytest.mark.parametrize('shift', [-1, 4])
def test_a_schedule_shift_outside_the_chunks_followed_ticks_is_refused(shift):
    controller, model = make(execute_ticks=4)
    with pytest.raises(ValueError, match=r'schedule shift must be in \[0, execute_ticks 4\)'):
        controller.shift_schedule(shift)
    assert controller.tick(inputs(0.0)).trajectory is not None and model.calls == 1


def test_execute_ticks_sets_the_gripper_from_the_followed_chunk_row():
    controller, model = make(execute_ticks=5)
    # The followed chunk opens for two rows, then closes. Every later chunk says "closed" in
    # its row 0 (FakeModel), so a controller that read the newest chunk would close at tick 1.
    model.next = lambda chunk: np.c_[chunk[:, :6], np.r_[np.zeros(2), np.ones(28)]]
    commands = [controller.tick(inputs(k * 0.1)).gripper for k in range(4)]
    assert commands == [0.0, None, 1.0, None]     # the first decision starts no hold


@pytest.mark.parametrize('interruption', ['stale', 'reset'])
def test_execute_ticks_replans_after_a_hold_or_a_new_episode(interruption):
    controller, model = make(execute_ticks=10)
    controller.tick(inputs(0.0))
    if interruption == 'stale':
        assert controller.tick(inputs(0.1, camera_age=5.0)).hold.startswith('stale')
    else:
        controller.reset()
    assert controller.tick(inputs(0.2)).trajectory is not None    # no stale chunk followed


def test_execute_ticks_still_rejects_a_non_finite_chunk():
    controller, model = make(execute_ticks=10)
    controller.tick(inputs(0.0))
    model.next = lambda chunk: np.full_like(chunk, np.inf)
    result = controller.tick(inputs(0.1))
    assert result.hold == 'non_finite' and model.rollbacks == 1
    assert result.trajectory is not None and np.all(result.trajectory.qd[-1] == 0)   # brakes


def test_relative_joints_out_of_range_are_refused():
    with pytest.raises(ValueError, match='relative_joints must be in'):
        ControllerConfig(relative_joints=7)


def test_execute_ticks_below_one_is_refused():
    with pytest.raises(ValueError, match='execute_ticks'):
        ControllerConfig(execute_ticks=0)


def test_an_arm_far_from_its_command_is_planned_from_where_it_is_measured():
    """The arm is not executing the last command (a reset sent it home, the controller
    rejected the trajectory): the next plan starts at rest at the measured joints, not at the
    command, which would ask for a jump."""
    controller, model = make(max_tracking_error_rad=0.2)
    for k in range(3):
        controller.tick(inputs(0.1 * k))
    elsewhere = HOME + np.array([0.5, 0, 0, 0, 0, 0])
    commanded = controller.commanded_motion(0.3, None).q
    assert np.abs(commanded - elsewhere).max() > 0.2
    # A chunk that starts where the arm is (as a relative-frame checkpoint's does).
    model.next = lambda chunk: np.concatenate([chunk[:, :6] - chunk[0, :6] + elsewhere,
                                               chunk[:, 6:]], 1)
    result = controller.tick(inputs(0.3, joints=elsewhere))
    assert result.hold is None
    np.testing.assert_array_equal(result.trajectory.start.q, elsewhere)
    assert np.all(result.trajectory.start.qd == 0) and controller.counters['tracking_lost'] == 1
    # Within the tolerance it still plans from the command (the arm lags it a little).
    lagging = controller.commanded_motion(0.4, None).q - 0.05
    result = controller.tick(inputs(0.4, joints=lagging))
    assert controller.counters['tracking_lost'] == 1
    assert np.abs(result.trajectory.start.q - lagging).max() == pytest.approx(0.05)


def test_a_stale_joint_reading_does_not_overrule_the_command():
    """Holding on stale joint states brakes from the command: the stale reading is where the
    arm was, and a brake to it would be the jump the check exists to avoid."""
    controller, model = make()
    for k in range(3):
        controller.tick(inputs(0.1 * k))
    commanded = controller.commanded_motion(0.3, None)
    stale = TickInputs(now=0.3, images={'wrist': None},
                       ages_s={'wrist': 0.01, 'joint_states': 5.0},
                       joint_positions=HOME + 0.5)
    result = controller.tick(stale)
    assert result.hold.startswith('stale:joint_states') and result.trajectory is not None
    np.testing.assert_allclose(result.trajectory.start.q, commanded.q, atol=1e-12)
    assert controller.counters['tracking_lost'] == 0


def test_after_a_reset_sends_the_arm_home_the_mock_arm_accepts_the_next_trajectory():
    """The closed loop that failed: a sim reset teleports the arm home between episodes while
    policy_node's command ends elsewhere. Planned from the command, every later trajectory
    asked the controller for a jump and was rejected, so the arm stood still all episode."""
    from remem_vla_ros.sim.evaluation import trajectory_command
    from remem_vla_ros.sim.mock_arm import MockArm, MockArmConfig

    arm = MockArm(MockArmConfig())
    controller, model = make(max_start_deviation_rad=1.0)
    far = HOME + np.array([0.6, -0.3, 0.3, 0, 0, 0])

    def send(result, now):
        arm.set_trajectory(trajectory_command(result.trajectory), now)

    now = 0.0
    for _ in range(40):                                  # 4 s at 10 Hz, towards far
        measured = arm.step(now).positions[:6]
        model.next = lambda chunk, q=measured: np.concatenate(
            [np.linspace(q, far, 31)[1:], chunk[:, 6:]], 1)
        send(controller.tick(inputs(now, joints=measured)), now)
        for k in range(1, 13):
            arm.step(now + k * 0.008)
        now += 0.1
    assert np.abs(arm.step(now).positions[:6] - HOME).max() > 0.3
    arm.reset()                                          # home, as sim_graph's episode reset
    controller.reset()
    measured = arm.step(now).positions[:6]
    np.testing.assert_allclose(measured, HOME, atol=1e-9)
    send(controller.tick(inputs(now, joints=measured)), now)   # raises if rejected
    assert controller.counters['tracking_lost'] == 1
