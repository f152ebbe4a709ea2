# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The pure JTC emulation: every rejection rule, replacement, interpolation and limits."""
import math

import numpy as np
import pytest

from remem_vla_ros.sim.trajectory_controller import (
    RejectReason, TrajectoryCommand, TrajectoryController, TrajectoryControllerConfig,
    TrajectoryPoint, TrajectoryRejected)
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES, UR5Kinematics

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
DT = 1.0 / 125.0


@pytest.fixture(scope='module')
def limits():
    return UR5Kinematics().limits


def make_controller(limits, **config):
    return TrajectoryController(TrajectoryControllerConfig(**config), limits, HOME)


def point(t, offset=0.0, velocities=(), accelerations=(), effort=()):
    return TrajectoryPoint(t, list(HOME + offset), list(velocities), list(accelerations),
                           list(effort))


def command(*points, names=UR_JOINT_NAMES, stamp=0.0):
    return TrajectoryCommand(list(names), list(points), stamp)


def run(controller, t0, t1):
    """Step the controller from t0 to t1 at the control rate; return times and desired."""
    times = np.arange(t0, t1, DT)
    desired = []
    for t in times:
        controller.update(t)
        desired.append(controller.desired.positions)
    return times, np.array(desired)


REJECTIONS = [
    (RejectReason.JOINT_NAMES, command(point(1.0), names=UR_JOINT_NAMES[:5])),
    (RejectReason.JOINT_NAMES, command(point(1.0), names=[*UR_JOINT_NAMES[:5], 'elbow'])),
    (RejectReason.JOINT_NAMES, command(point(1.0), names=[*UR_JOINT_NAMES[:5], 'elbow_joint'])),
    (RejectReason.JOINT_NAMES, command(point(1.0), names=[])),
    (RejectReason.EMPTY, command()),
    (RejectReason.VECTOR_SIZE, command(TrajectoryPoint(1.0, list(HOME[:5])))),
    (RejectReason.VECTOR_SIZE, command(point(1.0, velocities=[0.0] * 5))),
    (RejectReason.VECTOR_SIZE, command(point(1.0, velocities=[0.0] * 6,
                                             accelerations=[0.0] * 7))),
    (RejectReason.VECTOR_SIZE, command(point(0.5, 0.1, velocities=[0.0] * 6), point(1.0))),
    (RejectReason.VECTOR_SIZE, command(point(1.0, effort=[0.0] * 6))),
    (RejectReason.NOT_FINITE, command(TrajectoryPoint(1.0, [math.nan, *HOME[1:]]))),
    (RejectReason.NOT_FINITE, command(point(1.0, velocities=[math.inf] + [0.0] * 5))),
    (RejectReason.NOT_FINITE, command(point(math.inf))),
    (RejectReason.TIME_NOT_INCREASING, command(point(1.0, 0.1), point(1.0, 0.2))),
    (RejectReason.TIME_NOT_INCREASING, command(point(1.0, 0.1), point(0.5, 0.2))),
    (RejectReason.TIME_NOT_INCREASING, command(point(-0.1))),
    (RejectReason.FINAL_VELOCITY, command(point(1.0, 0.1, velocities=[0.1] * 6))),
    (RejectReason.ENDS_IN_PAST, command(point(1.0, 0.1), stamp=5.0)),
    (RejectReason.POSITION_LIMIT, command(TrajectoryPoint(5.0, [0.0, -1.5708, 3.3, 0, 0, 0]))),
    (RejectReason.VELOCITY_LIMIT, command(point(0.1, 1.0))),      # 10 rad/s
    (RejectReason.VELOCITY_LIMIT, command(point(0.0, 0.5))),      # a jump now
]


@pytest.mark.parametrize('reason,bad', REJECTIONS,
                         ids=[f'{r.value}-{i}' for i, (r, _) in enumerate(REJECTIONS)])
def test_every_rejection_rule_leaves_the_arm_holding(limits, reason, bad):
    controller = make_controller(limits)
    now = 10.0
    controller.update(now)
    with pytest.raises(TrajectoryRejected) as error:
        controller.set_trajectory(bad, now)
    assert error.value.reason is reason
    assert controller.counters.rejected[reason.value] == 1
    assert controller.counters.accepted == 0
    _, desired = run(controller, now, now + 1.0)
    np.testing.assert_array_equal(desired, np.tile(HOME, (len(desired), 1)))


def test_rejection_keeps_the_running_trajectory(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(point(1.0, 0.3)), 0.0)
    run(controller, 0.0, 0.5)
    with pytest.raises(TrajectoryRejected):
        controller.set_trajectory(command(point(1.0, math.nan)), 0.5)
    _, desired = run(controller, 0.5, 1.2)
    np.testing.assert_allclose(desired[-1], HOME + 0.3)


def test_joint_names_in_any_order_are_mapped(limits):
    controller = make_controller(limits)
    order = [5, 4, 3, 2, 1, 0]
    target = HOME + np.arange(6) * 0.01
    names = [UR_JOINT_NAMES[i] for i in order]
    controller.set_trajectory(command(TrajectoryPoint(1.0, list(target[order])), names=names),
                              0.0)
    run(controller, 0.0, 1.1)
    np.testing.assert_allclose(controller.desired.positions, target)


def test_linear_interpolation_with_positions_only(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(point(1.0, 0.2), point(2.0, 0.0)), 0.0)
    times, desired = run(controller, 0.0, 2.5)
    expected = np.interp(times, [0.0, 1.0, 2.0], [0.0, 0.2, 0.0])
    np.testing.assert_allclose(desired - HOME, np.tile(expected[:, None], 6), atol=1e-9)


def test_cubic_passes_through_points_with_their_velocities(limits):
    controller = make_controller(limits)
    v = [0.3] * 6
    controller.set_trajectory(command(point(1.0, 0.2, velocities=v),
                                      point(2.0, 0.4, velocities=[0.0] * 6)), 0.0)
    trajectory = controller.active_trajectory
    p, vel, _ = trajectory.sample(1.0 - 1e-9)
    np.testing.assert_allclose(p, HOME + 0.2, atol=1e-6)
    np.testing.assert_allclose(vel, v, atol=1e-6)
    p, vel, _ = trajectory.sample(2.0)
    np.testing.assert_allclose(p, HOME + 0.4)
    np.testing.assert_allclose(vel, 0.0)


def test_quintic_matches_accelerations_at_points(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(
        point(1.0, 0.2, velocities=[0.2] * 6, accelerations=[0.5] * 6),
        point(2.0, 0.3, velocities=[0.0] * 6, accelerations=[0.0] * 6)), 0.0)
    trajectory = controller.active_trajectory
    p, v, a = trajectory.sample(1.0 + 1e-9)
    np.testing.assert_allclose(p, HOME + 0.2, atol=1e-6)
    np.testing.assert_allclose(v, 0.2, atol=1e-6)
    np.testing.assert_allclose(a, 0.5, atol=1e-5)


def test_the_last_point_is_held_at_rest(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(point(0.5, 0.1)), 0.0)
    run(controller, 0.0, 3.0)
    np.testing.assert_allclose(controller.desired.positions, HOME + 0.1)
    np.testing.assert_array_equal(controller.desired.velocities, 0.0)
    assert not controller.is_moving(3.0)


def test_replacement_mid_motion_has_no_position_jump(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(point(1.0, 0.5)), 0.0)
    run(controller, 0.0, 0.5)
    before = controller.desired.positions
    # The new trajectory's first point is far from where the arm is: the bridge starts from
    # the last desired state, so position stays continuous.
    controller.set_trajectory(command(point(1.0, -0.2)), 0.5)
    _, desired = run(controller, 0.5 + DT, 1.6)
    steps = np.abs(np.diff(np.vstack([before, desired]), axis=0))
    assert steps.max() <= 3.15 * DT
    np.testing.assert_allclose(desired[-1], HOME - 0.2)


def test_bridging_from_measured_state_steps_back_like_the_real_robot(limits):
    # With interpolate_from_desired_state off, streaming makes the desired state jump back
    # by the servo lag each time (the well-known sawtooth); with it on, it never does.
    for from_desired, expect_backstep in ((True, False), (False, True)):
        controller = make_controller(limits, interpolate_from_desired_state=from_desired,
                                     servo_delay_cycles=3)
        t, previous = 0.0, HOME.copy()
        backstep = False
        for k in range(20):            # a 10 Hz stream of 1 s trajectories along +0.2 rad/s
            controller.set_trajectory(command(point(1.0, 0.2 * (t + 1.0))), t)
            for _ in range(int(round(0.1 / DT))):
                t += DT
                controller.update(t)
                q = controller.desired.positions
                backstep |= bool(q[0] < previous[0] - 1e-9)
                previous = q
        assert backstep is expect_backstep


def test_future_stamp_bridges_until_its_first_point(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(point(0.5, 0.1), stamp=1.0), 0.0)
    times, desired = run(controller, 0.0, 2.0)
    # Arrives at the first point at stamp + time_from_start = 1.5 s, linearly from t = 0.
    expected = np.interp(times, [0.0, 1.5], [0.0, 0.1])
    np.testing.assert_allclose(desired[:, 0] - HOME[0], expected, atol=1e-9)


def test_past_stamp_runs_on_the_stamps_clock(limits):
    """A trajectory planned 40 ms before it arrives (policy_node's stamp_trajectories) keeps
    its schedule: the first point at stamp + 0.1 s is reached 60 ms after receipt, and the
    motion after it runs 40 ms ahead of the same trajectory started on receipt."""
    points = (point(0.1, 0.01), point(0.5, 0.05))
    stamped, zero = make_controller(limits), make_controller(limits)
    stamped.set_trajectory(command(*points, stamp=1.0 - 0.04), 1.0)
    zero.set_trajectory(command(*points), 1.0)
    times, desired = run(stamped, 1.0, 1.6)
    _, desired_zero = run(zero, 1.0, 1.6)
    expected = np.interp(times, [1.0, 1.06, 1.46], [0.0, 0.01, 0.05])
    np.testing.assert_allclose(desired[:, 0] - HOME[0], expected, atol=1e-9)
    late = np.interp(times, [1.0, 1.1, 1.5], [0.0, 0.01, 0.05])
    np.testing.assert_allclose(desired_zero[:, 0] - HOME[0], late, atol=1e-9)


def test_velocity_scale_tightens_the_limit(limits):
    ok = command(point(1.0, 1.4))   # 1.4 rad/s: within 3.15, above 0.3 of it
    make_controller(limits).set_trajectory(ok, 0.0)
    with pytest.raises(TrajectoryRejected) as error:
        make_controller(limits, velocity_scale=0.3).set_trajectory(ok, 0.0)
    assert error.value.reason is RejectReason.VELOCITY_LIMIT


def test_cubic_overshoot_past_a_position_limit_is_rejected(limits):
    # Waypoints inside the elbow limit, but the cubic between them swings past pi.
    q0 = list(HOME)
    q0[2] = 3.0
    q1 = list(HOME)
    q1[2] = 3.1
    v0 = [0.0] * 6
    v0[2] = 1.5
    controller = make_controller(limits)
    with pytest.raises(TrajectoryRejected) as error:
        controller.set_trajectory(TrajectoryCommand(
            list(UR_JOINT_NAMES),
            [TrajectoryPoint(2.0, q0, v0), TrajectoryPoint(2.5, q1, [0.0] * 6)]), 0.0)
    # The cubic peaks at 3.1445 rad, past the elbow's pi.
    assert error.value.reason is RejectReason.POSITION_LIMIT


def test_measured_state_lags_by_the_servo_delay(limits):
    controller = make_controller(limits, servo_delay_cycles=2)
    controller.set_trajectory(command(point(1.0, 0.5)), 0.0)
    desired, measured = [], []
    for t in np.arange(0.0, 0.5, DT):
        measured.append(controller.update(t).positions)
        desired.append(controller.desired.positions)
    np.testing.assert_array_equal(measured[10:], desired[8:-2])


def test_reset_stops_and_returns_home(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(point(1.0, 0.5)), 0.0)
    run(controller, 0.0, 0.5)
    controller.reset(HOME)
    assert controller.active_trajectory is None
    np.testing.assert_array_equal(controller.measured.positions, HOME)


def test_invalid_config_is_refused():
    with pytest.raises(ValueError, match='velocity_scale'):
        TrajectoryControllerConfig(velocity_scale=0.0)


def test_vectorised_sampling_equals_pointwise_sampling(limits):
    controller = make_controller(limits)
    controller.set_trajectory(command(
        point(0.3, 0.1, velocities=[0.2] * 6, accelerations=[0.1] * 6),
        point(0.7, 0.2, velocities=[0.1] * 6, accelerations=[0.0] * 6),
        point(1.0, 0.25, velocities=[0.0] * 6, accelerations=[0.0] * 6)), 0.0)
    trajectory = controller.active_trajectory
    times = np.linspace(-0.5, 1.5, 401)
    positions, velocities = trajectory.sample_many(times)
    for t, p, v in zip(times, positions, velocities):
        expected_p, expected_v, _ = trajectory.sample(t)
        np.testing.assert_allclose(p, expected_p, atol=1e-12)
        np.testing.assert_allclose(v, expected_v, atol=1e-12)
