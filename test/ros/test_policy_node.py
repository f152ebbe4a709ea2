# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""policy_node in closed loop through real processes: policy_node + mock_arm_node + cameras
published by the test, with a tiny checkpoint built here through the model API."""

import numpy as np
import pytest
import torch
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from remem_vla_ros.control.controller import drawn_schedule_shift
from remem_vla_ros.control.smoothing import JointMotion, Trajectory
from remem_vla_ros.model.checkpoint import CheckpointInfo, save_checkpoint
from remem_vla_ros.model.config import preset
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.ros.conversions import time_to_ns, time_to_seconds
from remem_vla_ros.ros.graph import call_service, wait_for_service
from remem_vla_ros.ros.policy_node import LATCHED, publish_schedule, trajectory_msg
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES

HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
# Chunks to look through after a reset for the fresh episode's first one (see the reset test).
AFTER_RESET = 10
CAMERAS = ('/wrist_camera/color/image_raw', '/third_person_camera/color/image_raw')
# The wrist frames are stamped this long before they are sent (a driver stamping at capture):
# the frame age on /diagnostics must count from the stamp, not from the arrival.
WRIST_CAPTURE_LAG_S = 0.4
MAX_VELOCITY, MAX_ACCELERATION = 1.0, 2.0


def build_checkpoint(path, offset_low, offset_high):
    """Random tiny weights; normalisation puts every chunk target in HOME + [low, high]."""
    torch.manual_seed(0)
    config = preset('tiny').replace(**{'image_size': 32, 'action_head.sample_steps': 4,
                                       'image_head.image_size': 16})
    policy = ReMemVLA(config)
    low = [*(HOME + offset_low), 0.0]
    high = [*(HOME + offset_high), 1.0]
    policy.set_normalization({'min': low, 'max': high}, {'min': low, 'max': high})
    save_checkpoint(policy, path, CheckpointInfo(config, fps=10.0, joint_names=UR_JOINT_NAMES,
                                                 extra={'tasks': ['follow'], 'image_size': 64}))
    return path


@pytest.fixture(scope='module')
def checkpoint(tmp_path_factory):
    return build_checkpoint(tmp_path_factory.mktemp('ckpt') / 'tiny', 0.05, 0.1)


class Rig:
    """The test's side of the loop: cameras out; trajectories, arm, diagnostics in."""

    def __init__(self, ros):
        self.ros = ros
        node = ros.node
        self.publishing = True
        self.cameras = [node.create_publisher(Image, t, 10) for t in CAMERAS]
        image = np.zeros((64, 64, 3), np.uint8)
        image[:, 20:30] = 200
        self.image = image
        node.create_timer(0.05, self._publish_cameras)
        self.trajectories = []
        self.received_ns = []       # when each trajectory arrived, ROS time
        node.create_subscription(JointTrajectory,
                                 '/scaled_joint_trajectory_controller/joint_trajectory',
                                 self._on_trajectory, 100)
        self.chunks = []
        node.create_subscription(Float64MultiArray, '/policy_node/action_chunk',
                                 lambda m: self.chunks.append(np.array(m.data).reshape(-1, 7)),
                                 100)
        self.states = []
        node.create_subscription(JointState, '/joint_states',
                                 lambda m: self.states.append(np.array(m.position[:6])), 100)
        self.diag = {}
        self.steps = []         # policy_node's episode_step, every diagnostics message
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.interventions = []     # who drives (True: the operator), as a recorder sees it
        node.create_subscription(Bool, '/intervention',
                                 lambda m: self.interventions.append(m.data), LATCHED)
        self.reset = node.create_client(Trigger, '/policy_node/reset_episode')
        self.enable = node.create_client(SetBool, '/policy_node/enable')

    def _on_trajectory(self, msg):
        self.received_ns.append(self.ros.node.get_clock().now().nanoseconds)
        self.trajectories.append(msg)

    def _publish_cameras(self):
        if not self.publishing:
            return
        now = self.ros.node.get_clock().now()
        for publisher, lag_s in zip(self.cameras, (WRIST_CAPTURE_LAG_S, 0.0)):
            msg = Image(height=64, width=64, encoding='rgb8', step=64 * 3,
                        data=self.image.tobytes())
            msg.header.stamp = (now - Duration(seconds=lag_s)).to_msg()
            publisher.publish(msg)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diag[status.name] = {kv.key: kv.value for kv in status.values}
            if status.name == 'policy_node: policy' and 'episode_step' in self.diag[status.name]:
                self.steps.append(int(self.diag[status.name]['episode_step']))

    def step_restarted(self, since):
        """Whether the episode step went down in a diagnostics message after ``since`` (an index
        into ``steps``): within an episode it only grows."""
        after = self.steps[max(since - 1, 0):]
        return any(b < a for a, b in zip(after, after[1:]))

    def policy(self, key, default=None):
        return self.diag.get('policy_node: policy', {}).get(key, default)

    def arm_stats(self, key):
        return int(self.diag.get('mock_arm_node: trajectory controller', {}).get(key, -1))

    def wait(self, condition, what, timeout_s=30.0):
        self.ros.spin_until(condition, timeout_s, what)


def start(launch, checkpoint, *params):
    launch('mock_arm_node', '--ros-args', '-p', 'diagnostics.period_s:=0.2')
    args = ['--ros-args', '-p', f'checkpoint:={checkpoint}', '-p', 'diagnostics.period_s:=0.2',
            '-p', f'limits.max_velocity_rad_s:={MAX_VELOCITY}',
            '-p', f'limits.max_acceleration_rad_s2:={MAX_ACCELERATION}']
    for p in params:
        args += ['-p', p]
    return launch('policy_node', *args)


def check_trajectory(msg, stamped=False):
    assert msg.joint_names == list(UR_JOINT_NAMES)
    if not stamped:
        assert msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0
    t = [time_to_seconds(p.time_from_start) for p in msg.points]
    assert t[0] > 0 and np.all(np.diff(t) > 0)
    qd = np.array([p.velocities for p in msg.points])
    qdd = np.array([p.accelerations for p in msg.points])
    assert qd.shape[1] == 6 and qdd.shape[1] == 6
    assert np.abs(qd).max() <= MAX_VELOCITY + 1e-6
    assert np.abs(qdd).max() <= MAX_ACCELERATION + 1e-6
    assert np.all(qd[-1] == 0) and np.all(qdd[-1] == 0)


def test_closed_loop_reset_stale_and_disable(ros, launch, checkpoint):
    rig = Rig(ros)
    start(launch, checkpoint, 'auto_start:=true', 'intervention_topic:=/intervention')
    rig.wait(lambda: len(rig.trajectories) >= 15, '15 trajectories from policy_node', 60)
    # Executing from the start: the policy drives (latched, so a late recorder gets it too).
    rig.wait(lambda: rig.interventions, 'who drives, on /intervention')
    assert rig.interventions == [False]
    for msg in rig.trajectories:
        check_trajectory(msg)
    # The mock arm (the UR controller's rules) accepted them all, and the arm went where the
    # chunks point: HOME + [0.05, 0.1] on every joint.
    rig.wait(lambda: rig.arm_stats('accepted') >= 10, 'the arm accepting trajectories')
    assert rig.arm_stats('rejected_total') == 0
    rig.wait(lambda: rig.states and np.all(rig.states[-1] - HOME > 0.03),
             'the arm moving along the chunks')
    # Tracking with jerk limits (and braking on a hold) overshoots a little, never far.
    assert np.all(rig.states[-1] - HOME < 0.2)
    # Input ages by header stamp: the wrist frames were captured WRIST_CAPTURE_LAG_S before
    # they were sent, the others when sent; at most a camera period (50 ms) plus the delivery
    # and the tick's own wait on top. Arrival-based ages would put both near 0.
    rig.wait(lambda: rig.policy('frame_age_ms.wrist_mean') is not None, 'frame ages')
    wrist = float(rig.policy('frame_age_ms.wrist_mean'))
    third = float(rig.policy('frame_age_ms.third_person_mean'))
    assert WRIST_CAPTURE_LAG_S * 1e3 <= wrist < WRIST_CAPTURE_LAG_S * 1e3 + 200
    assert 0 <= third < 200
    assert 0 <= float(rig.policy('joint_states_age_ms_mean')) < 200
    # Those wrist stamps are older than staleness.camera_max_age_s (0.2 s) while the frames
    # arrive fresh: not a capture time to pair joints with (a camera on another clock). Every
    # tick then observes at its start with the newest joints, says so, and still executes.
    assert int(rig.policy('unpaired_ticks')) >= int(rig.policy('executed_ticks')) > 0

    # Reset: a fresh memory. The step restarts, and with the same images and the reseeded
    # noise the first chunk equals the first chunk of the first episode.
    rig.wait(lambda: int(rig.policy('episode_step', 0)) >= 5, 'episode step 5')
    wait_for_service(ros.executor, rig.reset)
    assert rig.policy('instruction') == 'follow'            # the checkpoint's only task
    first_chunk = rig.chunks[0]
    count = len(rig.chunks)
    steps = len(rig.steps)
    instruction = ros.node.create_publisher(String, '/policy_node/instruction', 10)
    instruction.publish(String(data='follow'))   # the next episode's (same: same chunks)
    assert call_service(ros.executor, rig.reset, Trigger.Request()).success
    # Chunks published before the reset may still be on their way to this process (on a loaded
    # 2-core CI machine more than 3 were), so look at the next AFTER_RESET. Only a fresh memory
    # gives the first chunk again: from step 1 on the memory makes every chunk differ.
    rig.wait(lambda: len(rig.chunks) >= count + AFTER_RESET, 'chunks after the reset')
    assert any(np.allclose(c, first_chunk, atol=1e-6)
               for c in rig.chunks[count:count + AFTER_RESET])
    assert not np.allclose(rig.chunks[count - 1], first_chunk, atol=1e-6)
    rig.wait(lambda: rig.step_restarted(steps), 'the step restarting')

    # The noise seed is read at every reset: another seed, another first chunk. A seed out of
    # range is refused and changes nothing.
    parameters = ros.node.create_client(SetParameters, '/policy_node/set_parameters')
    wait_for_service(ros.executor, parameters)

    def set_seed(value):
        request = SetParameters.Request(parameters=[
            Parameter('seed', Parameter.Type.INTEGER, value).to_parameter_msg()])
        return call_service(ros.executor, parameters, request).results[0].successful

    assert not set_seed(-1)
    assert set_seed(7)
    count = len(rig.chunks)
    assert call_service(ros.executor, rig.reset, Trigger.Request()).success
    rig.wait(lambda: len(rig.chunks) >= count + AFTER_RESET, 'chunks after the reset, seed 7')
    assert not any(np.allclose(c, first_chunk, atol=1e-6)
                   for c in rig.chunks[count:count + AFTER_RESET])
    assert set_seed(0)
    count = len(rig.chunks)
    steps = len(rig.steps)
    assert call_service(ros.executor, rig.reset, Trigger.Request()).success
    rig.wait(lambda: len(rig.chunks) >= count + AFTER_RESET, 'chunks after the reset, seed 0')
    assert any(np.allclose(c, first_chunk, atol=1e-6)
               for c in rig.chunks[count:count + AFTER_RESET])
    rig.wait(lambda: rig.step_restarted(steps), 'the step restarting')

    # Stale cameras: hold, no forward (the step stops), nothing but one braking trajectory.
    rig.publishing = False
    rig.wait(lambda: rig.policy('holding', '').startswith('stale'), 'holding on stale cameras')
    ros.spin_for(0.5)       # let the braking trajectory and a late diagnostics message land
    step = rig.policy('episode_step')
    count = len(rig.trajectories)
    ros.spin_for(1.0)
    assert rig.policy('episode_step') == step and len(rig.trajectories) == count
    assert int(rig.policy('stale.wrist', 0)) > 0
    rig.publishing = True
    rig.wait(lambda: rig.policy('holding') == '', 'executing again when cameras return')

    # Disabled: nothing is published, and /intervention says the operator drives now.
    assert call_service(ros.executor, rig.enable, SetBool.Request(data=False)).success
    rig.wait(lambda: rig.policy('holding') == 'disabled', 'holding when disabled')
    rig.wait(lambda: rig.interventions[-1:] == [True], 'the operator driving, on /intervention')
    ros.spin_for(0.5)
    count = len(rig.trajectories)
    ros.spin_for(1.0)
    assert len(rig.trajectories) == count


def test_a_drawn_schedule_phase_shortens_each_episodes_first_chunk(ros, launch, checkpoint):
    """draw_schedule_phase: at every reset the episode's first chunk is followed execute_ticks
    minus the draw from the seed of that moment (control/controller.py drawn_schedule_shift,
    as fast mode), the next ones execute_ticks."""
    short = next(s for s in range(1000) if drawn_schedule_shift(s, 30) == 29)
    full = next(s for s in range(1000) if drawn_schedule_shift(s, 30) == 0)
    rig = Rig(ros)
    start(launch, checkpoint, 'auto_start:=true', 'execute_ticks:=30',
          'draw_schedule_phase:=true', f'seed:={full}')
    rig.wait(lambda: rig.arm_stats('accepted') >= 2 and rig.policy('holding') == '',
             'the node executing', 60)
    wait_for_service(ros.executor, rig.reset)
    parameters = ros.node.create_client(SetParameters, '/policy_node/set_parameters')
    wait_for_service(ros.executor, parameters)

    def replans():
        """executed_ticks (chunks executed, not holds) from a diagnostics message sent now."""
        count = len(rig.steps)
        rig.wait(lambda: len(rig.steps) > count, 'a fresh diagnostics message')
        return int(rig.policy('executed_ticks'))

    def new_episode(seed):
        request = SetParameters.Request(parameters=[
            Parameter('seed', Parameter.Type.INTEGER, seed).to_parameter_msg()])
        assert call_service(ros.executor, parameters, request).results[0].successful
        response = call_service(ros.executor, rig.reset, Trigger.Request())
        assert response.success
        return response.message

    # Each reset re-plans at its next tick; what follows is the draw's. The reset comes early
    # in a 3 s chunk, and 1 s after it the count is read: the next chunk is 2 s away unless
    # the first was followed 1 tick (0.1 s at 10 Hz), then one more came at once.
    assert new_episode(full) == "new episode: 'follow', first chunk followed 30 ticks"
    ros.spin_for(0.5)
    executed = []
    for seed in (full, short):
        before = replans()
        message = new_episode(seed)
        ros.spin_for(1.0)
        executed.append(replans() - before)
    assert message == "new episode: 'follow', first chunk followed 1 ticks"
    assert executed == [1, 2]


@pytest.mark.parametrize('stamp_ns', [0, 1_000_000_000_000])
def test_a_trajectory_published_late_keeps_its_plans_schedule(stamp_ns):
    """30 ms after its plan, the points from 0.13 s on go out; a zero stamp counts their
    times from the publish (the controller starts on receipt), a stamp keeps the plan's."""
    t = np.arange(1, 21) * 0.02
    q = np.outer(t, np.ones(6))
    trajectory = Trajectory(JointMotion(np.zeros(6), np.zeros(6), np.zeros(6)), t, q,
                            np.ones_like(q), np.zeros_like(q))
    msg = trajectory_msg(trajectory, UR_JOINT_NAMES, 0.1, elapsed_s=0.03, stamp_ns=stamp_ns)
    sent = np.array([time_to_seconds(p.time_from_start) for p in msg.points])
    kept = t >= 0.13 - 1e-12
    np.testing.assert_allclose(sent, t[kept] - (0.03 if stamp_ns == 0 else 0.0), atol=1e-9)
    np.testing.assert_allclose([p.positions[0] for p in msg.points], t[kept])
    assert time_to_ns(msg.header.stamp) == stamp_ns


@pytest.mark.parametrize('elapsed, duration, stamp, compensate, expected', [
    (0.03, 3.0, False, True, (0.03, False, False)),     # zero stamp, times from the publish
    (0.03, 3.0, False, False, (0.0, False, False)),     # as planned at the publish
    (0.03, 3.0, True, True, (0.03, True, False)),       # stamped with the plan
    (0.12, 3.0, True, True, (0.0, False, True)),        # held up past the 0.1 s lead: late
    (-0.001, 3.0, True, True, (0.0, False, True)),      # a clock gone backwards
    (0.03, 0.12, True, True, (0.0, False, False)),      # a brake over within the lead: whole
])
def test_publish_schedule(elapsed, duration, stamp, compensate, expected):
    assert publish_schedule(elapsed, duration, 0.1, stamp, compensate) == expected


def test_stamped_trajectories_start_when_planned_and_the_arm_follows(ros, launch, checkpoint):
    rig = Rig(ros)
    start(launch, checkpoint, 'auto_start:=true', 'smoothing.stamp_trajectories:=true')
    rig.wait(lambda: rig.arm_stats('accepted') >= 10, 'the arm accepting trajectories', 60)
    # Once running, the arm takes every stamped trajectory. (At startup on a loaded CI machine
    # it refused one delivered so late that its bridge needed 3.4 rad/s: stamping needs a fast
    # delivery, which is why it is off by default; BENCHMARKS.md.)
    ros.spin_for(0.5)       # a refusal before now is on /diagnostics by then
    rejected, count = rig.arm_stats('rejected_total'), len(rig.trajectories)
    rig.wait(lambda: len(rig.trajectories) >= count + 10, '10 more trajectories')
    rig.wait(lambda: rig.states and np.all(rig.states[-1] - HOME > 0.03),
             'the arm moving along the chunks')
    assert rig.arm_stats('rejected_total') == rejected
    stamps = [time_to_ns(m.header.stamp) for m in rig.trajectories]
    for msg in rig.trajectories:
        check_trajectory(msg, stamped=True)
    # Stamped with the instant each was planned: before it arrived, by the smoothing, the
    # publish and the delivery (a zero stamp is one held up past the lead: late_publishes).
    # On a loaded 2-core CI machine the first few took up to 0.6 s to reach this process; the
    # rest 22-50 ms. So the bounds are on the median.
    late = [(r - s) * 1e-9 for s, r in zip(stamps, rig.received_ns) if s]
    assert len(late) >= 0.8 * len(stamps)
    assert min(late) > 0 and np.median(late) < 0.2
    # The first point is smoothing.first_point_s after the publish, so the controller's bridge
    # into it (from its receipt) loses only the delivery, not the node's own time (seen on a
    # quiet machine: bridges of 91-98 ms after 21-29 ms from plan to receipt).
    first = [m.points[0].time_from_start for s, m in zip(stamps, rig.trajectories) if s]
    bridges = [time_to_seconds(f) - lag for f, lag in zip(first, late)]
    assert np.median(bridges) > 0.03
    rig.wait(lambda: rig.policy('late_publishes', '').isdigit(),
             'late_publishes on /diagnostics')


def test_killed_mid_motion_the_arm_stops_by_itself(ros, launch, checkpoint):
    rig = Rig(ros)
    node = start(launch, checkpoint, 'auto_start:=true')
    rig.wait(lambda: len(rig.trajectories) >= 5, 'trajectories', 60)
    rig.wait(lambda: len(rig.states) > 2 and np.abs(rig.states[-1] - rig.states[-2]).max()
             > 1e-5, 'the arm moving')
    node.kill()
    # Every trajectory ends at rest: the last one finishes, then the arm is still.
    rig.wait(lambda: len(rig.states) > 20 and np.abs(rig.states[-1] - rig.states[-20]).max()
             < 1e-9, 'the arm at rest after the node died', 8.0)


def test_a_restarted_node_resumes_its_episode(ros, launch, checkpoint, tmp_path):
    rig = Rig(ros)
    memory = tmp_path / 'episode.memory'
    node = start(launch, checkpoint, 'auto_start:=true', 'persistence.enabled:=true',
                 f'persistence.path:={memory}')
    rig.wait(lambda: int(rig.policy('episode_step', 0)) >= 8, 'episode step 8', 60)
    node.kill()
    rig.diag.clear()
    launch('policy_node', '--ros-args', '-p', f'checkpoint:={checkpoint}', '-p',
           'auto_start:=true', '-p', 'persistence.enabled:=true', '-p',
           f'persistence.path:={memory}', '-p', 'resume_episode:=true', '-p',
           'diagnostics.period_s:=0.2')
    rig.wait(lambda: rig.policy('episode_step') is not None, 'diagnostics of the new node', 60)
    # The tick in flight when the node was killed may be lost, never more.
    assert int(rig.policy('episode_step')) >= 7


def test_a_far_chunk_is_rejected_and_nothing_moves(ros, launch, tmp_path):
    far = build_checkpoint(tmp_path / 'far', 0.8, 0.9)        # 0.8 rad from where the arm is
    rig = Rig(ros)
    start(launch, far, 'auto_start:=true')
    rig.wait(lambda: int(rig.policy('rejected_chunks', 0)) >= 3, 'rejected chunks', 60)
    assert rig.policy('holding').startswith('start_deviation')
    assert not rig.trajectories


def test_a_checkpoint_for_other_joints_is_refused(launch, tmp_path):
    torch.manual_seed(0)
    config = preset('tiny').replace(image_size=32)
    path = save_checkpoint(ReMemVLA(config), tmp_path / 'franka', CheckpointInfo(
        config, joint_names=tuple(f'panda_joint{i}' for i in range(1, 7))))
    process = launch('policy_node', '--ros-args', '-p', f'checkpoint:={path}')
    assert process.process.wait(timeout=60) == 2
    assert 'trained on joints' in process.log()


@pytest.mark.parametrize('param,message', [
    ("cameras.names:=['left', 'right']", 'do not match the checkpoint'),
    ('rate_hz:=30.0', "differs from the checkpoint's fps"),
    ('execute_ticks:=500', 'is longer than the checkpoint'),
    ('ddim_steps:=500', "the checkpoint's DDPM timesteps"),
    ('checkpoint:=/nonexistent', 'not a checkpoint'),
])
def test_startup_validation_exits_with_one_message(launch, checkpoint, param, message):
    process = launch('policy_node', '--ros-args', '-p', f'checkpoint:={checkpoint}', '-p', param)
    assert process.process.wait(timeout=60) == 2
    assert message in process.log()
