# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""policy_node: ReMem-VLA driving a UR5 (+ Robotiq gripper) in closed loop at the model's fps.

Interface:
- subscribes the cameras (sensor_msgs/Image or CompressedImage, sensor-data QoS), /joint_states,
  and ``~/instruction`` (std_msgs/String: the instruction for the next episode);
- publishes ``/scaled_joint_trajectory_controller/joint_trajectory`` (JointTrajectory, zero
  stamp or, with smoothing.stamp_trajectories, its planned start; all six joints, ends at
  rest), the gripper command (Float64MultiArray, on change),
  /diagnostics, ``~/action_chunk`` (every tick's raw chunk, Float64MultiArray K x 7),
  ``~/executed_chunk`` (the same, only for a chunk the tick executed: the trajectory was made
  from it) and ``~/past_frame_prediction`` (the POP image, computed only while someone
  subscribes);
- serves ``~/reset_episode`` (std_srvs/Trigger) and ``~/enable`` (std_srvs/SetBool);
- with ``intervention_topic`` set, publishes there who drives (std_msgs/Bool, True while
  disabled: the operator), for HG-DAgger recordings bag2dataset reads.

A thread of its own drives the ticks at the checkpoint's fps on an absolute schedule, so joint
states and services stay responsive in the executor while the model runs. All decisions are
in control/controller.py; the model and its memory in inference/runner.py.
"""
from __future__ import annotations

import math
import os
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import cv2
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import Bool, Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from remem_vla_ros.bag.images import ImageError, decode, square_resize
from remem_vla_ros.control.controller import (ControllerConfig, PolicyController, TickInputs,
                                              TickResult, drawn_schedule_shift)
from remem_vla_ros.control.gripper import Hysteresis
from remem_vla_ros.control.observation import JointHistory, observed_instant
from remem_vla_ros.control.safety import SafetyConfig
from remem_vla_ros.control.smoothing import SmoothingConfig, Trajectory
from remem_vla_ros.ros.conversions import (joints_from_msg, ns_to_time, seconds_to_duration,
                                           time_to_ns)
from remem_vla_ros.ros.node_main import run_node
from remem_vla_ros.ros.parameters import (
    declare_parameters, ParameterError, parameters_help, ParameterSpec)

NODE_NAME = 'policy_node'
UR_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
             'wrist_2_joint', 'wrist_3_joint')

# The controller's defaults are the dataclasses': fast-mode evaluation (sim/evaluation.py)
# builds its controller from them, so it runs what this node runs.
_CONTROL, _SAFETY, _SMOOTHING = ControllerConfig(), SafetyConfig(), SmoothingConfig()

# The last message kept for subscribers that join later (ROS 1's latched topics): a recorder
# started after policy_node still learns who drives.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

PARAMETERS = (
    ParameterSpec('checkpoint', '', 'checkpoint directory (config.json + model.safetensors); '
                  'required'),
    ParameterSpec('instruction', '', 'instruction of the first episode (later ones: publish on '
                  '~/instruction, then call ~/reset_episode); empty uses the checkpoint\'s task'),
    ParameterSpec('cameras.names', ['wrist', 'third_person'],
                  'camera names, as the checkpoint names them'),
    ParameterSpec('cameras.topics', ['/wrist_camera/color/image_raw',
                                     '/third_person_camera/color/image_raw'],
                  'one topic per camera name'),
    ParameterSpec('cameras.transports', ['raw', 'raw'],
                  'per camera: raw (sensor_msgs/Image) or compressed (CompressedImage)'),
    ParameterSpec('joint_states_topic', '/joint_states', 'sensor_msgs/JointState topic'),
    ParameterSpec('joint_prefix', '', 'prefix of the UR joint names (the driver\'s tf_prefix)'),
    ParameterSpec('trajectory_topic', '/scaled_joint_trajectory_controller/joint_trajectory',
                  'JointTrajectory command topic of the UR controller'),
    ParameterSpec('intervention_topic', '', 'empty = off; else publish std_msgs/Bool there '
                  '(transient local) at start and on every ~/enable change: True while the '
                  'policy is disabled (the operator drives), False while it executes. Record '
                  'it with the demos of an HG-DAgger session and bag2dataset gives the '
                  'policy\'s frames no action loss'),
    ParameterSpec('gripper.command_topic', '/gripper_controller/commands',
                  'gripper command topic (Float64MultiArray, 0 open, 1 closed)'),
    ParameterSpec('gripper.joint_name', 'robotiq_85_left_knuckle_joint',
                  'gripper joint in joint_states (the model\'s gripper state input)'),
    ParameterSpec('gripper.closed_threshold_rad', 0.4,
                  'gripper joint above this reads as closed (as bag2dataset\'s profile)',
                  min_value=0.0, max_value=10.0),
    ParameterSpec('gripper.state_hysteresis_rad', 0.1,
                  'band around the threshold where the read state does not change (as '
                  'bag2dataset\'s profile: the model sees the gripper as in training)',
                  min_value=0.0, max_value=10.0),
    ParameterSpec('gripper.command_threshold', _CONTROL.gripper_threshold,
                  'chunk gripper value above which to close',
                  min_value=0.0, max_value=1.0),
    ParameterSpec('gripper.command_hysteresis', _CONTROL.gripper_hysteresis,
                  'band around the threshold with no change',
                  min_value=0.0, max_value=1.0),
    ParameterSpec('gripper.command_min_hold_s', _CONTROL.gripper_min_hold_s,
                  'no gripper change sooner than this after the last (a chunk resampled while '
                  'the arm rests must not reopen a closing gripper), nor one the chunk itself '
                  'reverts within this time', min_value=0.0, max_value=10.0),
    ParameterSpec('execute_ticks', _CONTROL.execute_ticks,
                  'ticks each executed chunk is followed before the next '
                  'one replaces it (the model still runs every tick, so memory sees every '
                  'frame); 1 = replan every tick', min_value=1, max_value=1000),
    ParameterSpec('rebase_relative_chunks', _CONTROL.rebase_relative,
                  'relative-frame checkpoints: add the chunk\'s '
                  'joint motion to the commanded position instead of the measured joints (the '
                  'arm runs behind its command; from the measured joints each replanned chunk '
                  'asks for less motion than the demo made)'),
    ParameterSpec('rate_hz', 0.0, 'tick rate, Hz; 0 = the checkpoint\'s fps (its memory clock)',
                  min_value=0.0, max_value=100.0),
    ParameterSpec('allow_rate_mismatch', False, 'run at a rate_hz other than the checkpoint\'s '
                  'fps (memory time then drifts from training time)'),
    ParameterSpec('device', 'cpu', 'torch device, e.g. cpu or cuda'),
    ParameterSpec('torch_threads', 1, 'torch intra-op threads on a CPU device',
                  min_value=1, max_value=256),
    ParameterSpec('ddim_steps', 0, 'DDIM steps per chunk; 0 = the checkpoint\'s',
                  min_value=0, max_value=1000),
    ParameterSpec('seed', 0, 'seed of the DDIM noise, read at every ~/reset_episode (an '
                  'evaluation gives each episode its own)', min_value=0,
                  max_value=2**31 - 1, read_only=False),
    ParameterSpec('draw_schedule_phase', False, 'at every ~/reset_episode, follow the first '
                  'chunk 0 to execute_ticks - 1 ticks fewer, drawn from seed (as fast-mode '
                  'evaluation\'s --schedule-phase random): against a deterministic simulator a '
                  'schedule that starts at every episode\'s first tick tells a policy the time. '
                  'false: it starts there', read_only=False),
    ParameterSpec('limits.max_velocity_rad_s', _SMOOTHING.max_velocity,
                  'joint velocity limit of the smoothing',
                  min_value=0.01, max_value=3.14),
    ParameterSpec('limits.max_acceleration_rad_s2', _SMOOTHING.max_acceleration,
                  'joint acceleration limit',
                  min_value=0.01, max_value=20.0),
    ParameterSpec('limits.max_jerk_rad_s3', _SMOOTHING.max_jerk, 'joint jerk limit', min_value=0.1,
                  max_value=1000.0),
    ParameterSpec('limits.max_start_deviation_rad', _SAFETY.max_start_deviation_rad,
                  'reject a chunk whose first target is further than this from the command',
                  min_value=0.001, max_value=6.3),
    ParameterSpec('limits.max_tracking_error_rad', _SAFETY.max_tracking_error_rad,
                  'plan from the measured joints, not the last command, when the arm is further '
                  'than this from it (a rejected trajectory, a protective stop, a reset)',
                  min_value=0.001, max_value=6.3),
    ParameterSpec('smoothing.rate_hz', _SMOOTHING.rate_hz,
                  'trajectory points per second, ruckig\'s cycle (the '
                  'controller interpolates between them; 25 saves 1.5 ms a tick, and changed '
                  'closed-loop outcomes: BENCHMARKS.md)',
                  min_value=5.0, max_value=500.0),
    ParameterSpec('smoothing.lookahead_s', _SMOOTHING.lookahead_s,
                  'ruckig tracks the chunk this far ahead',
                  min_value=0.0, max_value=1.0),
    ParameterSpec('smoothing.first_point_s', 0.1, 'first published point this far after '
                  'the publish: the controller bridges to it from its own command (absorbs '
                  'delivery delay)',
                  min_value=0.0, max_value=1.0),
    ParameterSpec('smoothing.stamp_trajectories', False, 'stamp each trajectory with the '
                  'instant it was planned from, so the controller runs it on that schedule '
                  'from the plan, not from its receipt (a zero stamp leaves the arm the '
                  'delivery behind: BENCHMARKS.md). Only for a controller on this node\'s '
                  'clock (controller_manager on this machine, or one synchronised well inside '
                  'smoothing.first_point_s) and a delivery well inside first_point_s: one '
                  'delivered later makes the controller skip the points already due'),
    ParameterSpec('smoothing.compensate_latency', _CONTROL.compensate_latency,
                  'keep each chunk on its observation\'s '
                  'clock: actions due their times after the tick\'s start (its frames\' '
                  'capture with observation.pair_by_stamp), not after the forward pass, and a '
                  'relative chunk anchored at the command then; and a zero-stamped '
                  'trajectory\'s times counted from its publish, not its plan (a publish held '
                  'up longer than first_point_s is sent as planned then, counted as '
                  'late_publishes)'),
    ParameterSpec('observation.pair_by_stamp', True, 'observe the instant the frames were '
                  'captured (the oldest camera\'s header stamp): the model gets the joint '
                  'state of that stamp, as bag2dataset pairs them, not the newest one; falls '
                  'back to the newest (counted as unpaired) for unstamped frames or ones '
                  'stamped on another clock'),
    ParameterSpec('staleness.camera_max_age_s', _SAFETY.camera_max_age_s,
                  'hold when a camera frame is older',
                  min_value=0.001, max_value=10.0),
    ParameterSpec('staleness.joint_states_max_age_s', _SAFETY.joint_states_max_age_s,
                  'hold when joint states are older',
                  min_value=0.001, max_value=10.0),
    ParameterSpec('auto_start', False, 'execute from the start (else hold until ~/enable true)'),
    ParameterSpec('resume_episode', False, 'continue the episode saved by a previous run '
                  '(memory and step), if it was saved for this checkpoint'),
    ParameterSpec('persistence.path', '', 'where the episode is saved every tick; empty = '
                  '~/.ros/remem_vla_ros/policy_node.memory'),
    ParameterSpec('persistence.enabled', False, 'save the episode every tick'),
    ParameterSpec('urdf_path', '', 'UR5 URDF for the joint limits; empty = example-robot-data'),
    ParameterSpec('diagnostics.period_s', 1.0, '/diagnostics period, s', min_value=0.05,
                  max_value=60.0),
    ParameterSpec('overrun_warn_ticks', 10, 'warn after this many overruns in a row',
                  min_value=1, max_value=10000),
)

HELP = f'''usage: ros2 run remem_vla_ros {NODE_NAME} --ros-args -p checkpoint:=DIR [-p N:=V]...

Closed-loop ReMem-VLA control of a UR5: cameras + joint states in, smoothed joint trajectories
and gripper commands out, at the checkpoint's fps, with per-episode memory.
  ros2 service call /{NODE_NAME}/reset_episode std_srvs/srv/Trigger   # start an episode
  ros2 service call /{NODE_NAME}/enable std_srvs/srv/SetBool "{{data: true}}"  # execute

{parameters_help(NODE_NAME, PARAMETERS)}'''


class StartupError(RuntimeError):
    """The node cannot start with these parameters and this checkpoint."""


def validate(values: dict[str, Any], info) -> float:
    """Check the parameters against the checkpoint; :return: the tick rate."""
    if not values['checkpoint']:
        raise StartupError("parameter 'checkpoint' is required: -p checkpoint:=DIR")
    names, topics = values['cameras.names'], values['cameras.topics']
    transports = values['cameras.transports']
    if not len(names) == len(topics) == len(transports):
        raise StartupError(f'cameras.names, cameras.topics and cameras.transports need one '
                           f'entry per camera, got {len(names)}, {len(topics)}, '
                           f'{len(transports)}')
    bad = [t for t in transports if t not in ('raw', 'compressed')]
    if bad:
        raise StartupError(f'cameras.transports must be raw or compressed, got {bad}')
    if sorted(names) != sorted(info.camera_names):
        raise StartupError(f'cameras.names {list(names)} do not match the checkpoint\'s cameras '
                           f'{list(info.camera_names)}')
    prefix = values['joint_prefix']
    trained = tuple(n[len(prefix):] if prefix and n.startswith(prefix) else n
                    for n in info.joint_names)
    if trained != UR_JOINTS:
        raise StartupError(f'the checkpoint was trained on joints {list(info.joint_names)}, not '
                           f'the UR joints {list(UR_JOINTS)} in that order')
    rate = values['rate_hz'] or info.fps
    if abs(rate - info.fps) > 1e-6 and not values['allow_rate_mismatch']:
        raise StartupError(f'rate_hz {rate:g} differs from the checkpoint\'s fps {info.fps:g}: '
                           f'its memory advances once per frame at that rate; set '
                           f'allow_rate_mismatch:=true to run anyway')
    if values['execute_ticks'] > info.chunk_size:
        raise StartupError(f'execute_ticks {values["execute_ticks"]} is longer than the '
                           f'checkpoint\'s chunk of {info.chunk_size} steps')
    return rate


def trajectory_msg(trajectory: Trajectory, joints: tuple[str, ...], first_point_s: float,
                   elapsed_s: float = 0.0, stamp_ns: int = 0) -> JointTrajectory:
    """The JTC's accepted form: all joints, p/v/a, ends at rest.

    ``elapsed_s`` of the trajectory had gone by when it is published: its points from
    ``elapsed_s + first_point_s`` on are sent. The controller bridges from its own command to
    the first one, from the moment it receives the trajectory; a bridge of a few ms would turn
    any difference between the two (a delivery delay, two plans parting by their jerk) into a
    velocity spike, over 0.1 s it is smooth. Stamped ``stamp_ns`` (ROS time of the
    trajectory's t = 0), the points keep their times; with a zero stamp (start on receipt)
    their times count from the publish, so the arm does not run ``elapsed_s`` behind the plan.
    """
    shift = 0.0 if stamp_ns else elapsed_s
    msg = JointTrajectory(joint_names=list(joints))
    msg.header.stamp = ns_to_time(stamp_ns)
    for t, q, qd, qdd in zip(*trajectory.published(elapsed_s + first_point_s)):
        msg.points.append(JointTrajectoryPoint(
            positions=q.tolist(), velocities=qd.tolist(), accelerations=qdd.tolist(),
            time_from_start=seconds_to_duration(float(t) - shift)))
    return msg


def publish_schedule(elapsed_s: float, duration_s: float, first_point_s: float, stamp: bool,
                     compensate: bool, brake: bool = False) -> tuple[float, bool, bool]:
    """How a trajectory planned ``elapsed_s`` ago goes out: (the time of it already gone, to
    pass to trajectory_msg; whether to stamp it; whether the publish was late).

    One that ends within the lead (a short brake) goes whole, from receipt. A publish held up
    longer than the lead the controller gets, or a clock gone backwards, is late: sent as if
    planned now, the arm that much behind the plan. A brake is never stamped: stamped and
    delivered late it could end in the past and be refused, and the arm would not stop (seen
    at startup on loaded CI).
    """
    stamp = stamp and not brake
    if elapsed_s + first_point_s >= duration_s:
        return 0.0, False, False
    if not 0.0 <= elapsed_s <= first_point_s:
        return 0.0, False, True
    if stamp:
        return elapsed_s, True, False
    return (elapsed_s if compensate else 0.0), False, False


class _Latest:
    """The newest message of a stream, when it arrived (monotonic: what the staleness gates
    use) and its header stamp (ROS time, ns; 0 if unstamped: what the frame age reports)."""

    def __init__(self) -> None:
        self.value: Any = None
        self.stamp = -math.inf
        self.header_ns = 0
        self.converted: tuple[Any, np.ndarray] | None = None   # (message, frame) cache

    def set(self, value: Any, header_ns: int | None = None) -> None:
        if header_ns is None:
            header_ns = time_to_ns(value.header.stamp)
        self.value, self.stamp, self.header_ns = value, time.monotonic(), header_ns

    def age(self, now: float) -> float:
        return now - self.stamp


class PolicyNode(Node):

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        values = declare_parameters(self, PARAMETERS)
        if not values['checkpoint']:
            raise StartupError("parameter 'checkpoint' is required: -p checkpoint:=DIR")
        from remem_vla_ros.model.checkpoint import read_info
        from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
        info = read_info(values['checkpoint'])
        self.rate_hz = validate(values, info)
        self.values = values
        from remem_vla_ros.inference.runner import PolicyRunner
        import torch
        # On a CPU, intra-op threads that spin-wait starve the executor, the cameras and the
        # arm driver sharing the cores (measured: ticks 100x slower with 2 threads on 2 cores).
        torch.set_num_threads(values['torch_threads'])
        self.runner = PolicyRunner(values['checkpoint'], values['device'], values['ddim_steps'],
                                   values['seed'])
        self.runner.reset(values['instruction'] or _default_task(info))
        self.joints = tuple(values['joint_prefix'] + j for j in UR_JOINTS)
        limits = UR5Kinematics(values['urdf_path'] or None).limits
        self.controller = PolicyController(ControllerConfig(
            fps=self.rate_hz,
            safety=SafetyConfig(
                camera_max_age_s=values['staleness.camera_max_age_s'],
                joint_states_max_age_s=values['staleness.joint_states_max_age_s'],
                max_start_deviation_rad=values['limits.max_start_deviation_rad'],
                max_tracking_error_rad=values['limits.max_tracking_error_rad'],
                lower=tuple(limits.lower), upper=tuple(limits.upper)),
            smoothing=SmoothingConfig(
                rate_hz=values['smoothing.rate_hz'], lookahead_s=values['smoothing.lookahead_s'],
                max_velocity=min(values['limits.max_velocity_rad_s'],
                                 float(limits.velocity.min())),
                max_acceleration=values['limits.max_acceleration_rad_s2'],
                max_jerk=values['limits.max_jerk_rad_s3']),
            gripper_threshold=values['gripper.command_threshold'],
            gripper_hysteresis=values['gripper.command_hysteresis'],
            gripper_min_hold_s=values['gripper.command_min_hold_s'],
            execute_ticks=values['execute_ticks'],
            relative_joints=self.runner.relative_joints,
            rebase_relative=values['rebase_relative_chunks'],
            compensate_latency=values['smoothing.compensate_latency']),
            self.runner.infer, self.runner.rollback, clock=time.monotonic)
        self.controller.enabled = values['auto_start']
        self._draw_schedule_phase(values['seed'])
        self.first_point_s = values['smoothing.first_point_s']
        self.persistence = Path(values['persistence.path'] or os.path.expanduser(
            '~/.ros/remem_vla_ros/policy_node.memory'))
        if values['resume_episode']:
            if self.runner.restore(self.persistence):
                self.get_logger().info(f'resume_episode: continuing at step {self.runner.step}')
            else:
                self.get_logger().warn('resume_episode: no saved episode for this checkpoint '
                                       f'at {self.persistence}, starting a new one')

        self.lock = threading.Lock()        # runner + controller, across timer and services
        self.cameras = {n: _Latest() for n in values['cameras.names']}
        self.joint_state = _Latest()
        self.joint_history = JointHistory()     # (q, gripper) by stamp, about 1 s at 125 Hz
        self.gripper_state = Hysteresis(values['gripper.closed_threshold_rad'],
                                        values['gripper.state_hysteresis_rad'], closed=None)
        self.pending_instruction: str | None = None
        for name, topic, transport in zip(values['cameras.names'], values['cameras.topics'],
                                          values['cameras.transports']):
            kind = CompressedImage if transport == 'compressed' else Image
            self.create_subscription(kind, topic, self._camera_callback(name),
                                     qos_profile_sensor_data)
        self.create_subscription(JointState, values['joint_states_topic'], self._on_joints, 10)
        self.create_subscription(String, '~/instruction', self._on_instruction, 10)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.trajectory_pub = self.create_publisher(JointTrajectory, values['trajectory_topic'],
                                                    reliable)
        self.gripper_pub = self.create_publisher(Float64MultiArray,
                                                 values['gripper.command_topic'], 10)
        self.chunk_pub = self.create_publisher(Float64MultiArray, '~/action_chunk', 10)
        self.executed_chunk_pub = self.create_publisher(Float64MultiArray, '~/executed_chunk',
                                                        10)
        self.pop_pub = self.create_publisher(Image, '~/past_frame_prediction', 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.intervention_pub = self.create_publisher(
            Bool, values['intervention_topic'], LATCHED) if values['intervention_topic'] else None
        self._publish_intervention()
        self.create_service(Trigger, '~/reset_episode', self._on_reset)
        self.create_service(SetBool, '~/enable', self._on_enable)
        self.ticks = 0
        self.late_publishes = 0
        self.overruns = 0
        self.overruns_in_a_row = 0
        self.latencies: deque[float] = deque(maxlen=200)
        self.parts: deque[dict[str, float]] = deque(maxlen=200)
        self.last_hold: str | None = 'disabled' if not self.controller.enabled else None
        self._tick_times: deque[float] = deque(maxlen=50)
        self.create_timer(values['diagnostics.period_s'], self._publish_diagnostics)
        # The tick runs in a thread of its own on an absolute schedule (like a controller's
        # update loop), not as an executor timer: rclpy's MultiThreadedExecutor busy-spins
        # while a timer's callback group is occupied, and that spinning took the GIL from the
        # model (measured: a 24 ms tick became 1.1 s).
        self._stop = threading.Event()
        self._loop = threading.Thread(target=self._tick_loop, name='policy_tick', daemon=True)
        self._loop.start()
        self.get_logger().info(
            f'{NODE_NAME}: {values["checkpoint"]} ({info.config.backbone.identity}), '
            f'{self.rate_hz:g} Hz, cameras {list(info.camera_names)}, '
            f'{"executing" if self.controller.enabled else "holding until ~/enable"}')

    # -- inputs --------------------------------------------------------------------------------

    def _camera_callback(self, name: str):
        # Only store: converting every frame at 30 Hz per camera would compete for the GIL
        # with the model; the tick converts just the newest frame of each camera it uses.
        return self.cameras[name].set

    def _frames(self) -> tuple[dict[str, np.ndarray], list[int], float]:
        """The newest frame of each camera as RGB, cropped and resized as bag2dataset did;
        :return: frames, their header stamps (ns; read with the frames: a newer one may
        arrive meanwhile), conversion time in ms."""
        started = time.perf_counter()
        frames, stamps = {}, []
        for name, latest in self.cameras.items():
            msg = latest.value
            if msg is None:
                continue
            if latest.converted is None or latest.converted[0] is not msg:
                kind = 'sensor_msgs/msg/CompressedImage' if isinstance(msg, CompressedImage) \
                    else 'sensor_msgs/msg/Image'
                try:
                    bgr, _ = decode(msg, kind)
                except ImageError as error:
                    self.get_logger().error(f'camera {name}: {error}',
                                            throttle_duration_sec=5.0)
                    latest.stamp = -math.inf    # unusable: treated as stale
                    continue
                rgb = cv2.cvtColor(square_resize(bgr, self.runner.image_size),
                                   cv2.COLOR_BGR2RGB)
                latest.converted = (msg, rgb)
            frames[name] = latest.converted[1]
            stamps.append(time_to_ns(latest.converted[0].header.stamp))
        return frames, stamps, (time.perf_counter() - started) * 1e3

    def _observed(self, frame_stamps_ns: list[int], now_ns: int):
        """The instant the tick's frames show, with its joint state (control/observation.py),
        ``now_ns`` the tick's start on the ROS clock; None: the tick's start and the newest
        joint state."""
        if not self.values['observation.pair_by_stamp'] or not frame_stamps_ns:
            return None
        observed = observed_instant(
            frame_stamps_ns, now_ns, self.joint_history,
            self.values['staleness.camera_max_age_s'])
        if observed is None:
            self.controller.counters['unpaired'] += 1
        return observed

    def _stamp_ages_ms(self) -> dict[str, float]:
        """How old each input the tick uses is by its header stamp (capture time, where the
        driver stamps it), in ms: ``frame_age_ms.<camera>`` and ``joint_states_age_ms``.
        Unstamped inputs are left out."""
        now_ns = self.get_clock().now().nanoseconds
        streams = {f'frame_age_ms.{n}': c for n, c in self.cameras.items()}
        streams['joint_states_age_ms'] = self.joint_state
        return {key: (now_ns - latest.header_ns) / 1e6 for key, latest in streams.items()
                if latest.value is not None and latest.header_ns > 0}

    def _on_joints(self, msg: JointState) -> None:
        joints = joints_from_msg(msg, self.joints, self.values['gripper.joint_name'])
        if joints is None:
            return
        q, gripper_rad = joints
        if not np.all(np.isfinite(q)):
            # Never plan from a NaN: the stream goes stale and the arm holds.
            self.get_logger().error('non-finite joint positions ignored',
                                    throttle_duration_sec=5.0)
            return
        gripper = self.gripper_state(gripper_rad)
        stamp_ns = time_to_ns(msg.header.stamp)
        self.joint_state.set((q, gripper), stamp_ns)
        if stamp_ns > 0:
            self.joint_history.add(stamp_ns, (q, gripper))

    def _on_instruction(self, msg: String) -> None:
        self.pending_instruction = msg.data
        self.get_logger().info(f'instruction for the next episode: {msg.data!r}')

    # -- the tick ------------------------------------------------------------------------------

    def _tick_loop(self) -> None:
        period = 1.0 / self.rate_hz
        deadline = time.monotonic()
        while not self._stop.is_set():
            try:
                self._tick()
            except Exception as error:  # a tick must never kill the loop silently
                if not self.context.ok():
                    return      # SIGINT shut the context down: nothing left to publish to
                self.get_logger().error(f'tick failed, holding: {error!r}')
                with self.lock:
                    held = self.controller.hold(time.monotonic(), 'tick_failed')
                self._publish(held)
            deadline += period
            delay = deadline - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -period:
                deadline = time.monotonic()     # missed whole periods: do not burst

    def destroy_node(self) -> None:
        self._stop.set()
        self._loop.join(timeout=5.0)
        super().destroy_node()

    def _tick(self) -> None:
        started = time.monotonic()
        started_ns = self.get_clock().now().nanoseconds      # the same instant, ROS clock
        self._tick_times.append(started)
        images, frame_stamps_ns, conversion_ms = self._frames()
        stamp_ages = self._stamp_ages_ms()
        ages = {n: c.age(started) for n, c in self.cameras.items()}
        ages['joint_states'] = self.joint_state.age(started)
        joints = self.joint_state.value
        want_pop = self.pop_pub.get_subscription_count() > 0
        with self.lock:
            observed = self._observed(frame_stamps_ns, started_ns)
            seen = joints if observed is None else observed.joints
            step_before = self.runner.step
            result = self.controller.tick(TickInputs(
                now=started, images=images, ages_s=ages,
                joint_positions=None if joints is None else joints[0],
                state=None if seen is None else np.append(seen[0], seen[1]),
                observed_at=None if observed is None else started - observed.age_s,
                observed_positions=None if observed is None else observed.joints[0]),
                want_pop)
            # Saved whenever the memory advanced (a rejected chunk's observation counts too).
            if self.runner.step != step_before and self.values['persistence.enabled']:
                self.runner.snapshot(self.persistence)
            step = self.runner.step
        publish_started = time.monotonic()
        self._publish(result)
        if result.gripper is not None:
            self.gripper_pub.publish(Float64MultiArray(data=[result.gripper]))
        if result.chunk is not None:
            chunk = _chunk_msg(result.chunk)
            self.chunk_pub.publish(chunk)
            if result.trajectory is not None and result.hold is None:     # not a brake
                self.executed_chunk_pub.publish(chunk)
        if result.pop is not None:
            self.pop_pub.publish(_image_msg(result.pop, self.get_clock().now().to_msg()))
        if result.hold != self.last_hold:
            if result.hold:
                self.get_logger().warn(f'holding: {result.hold} (episode step {step})')
            else:
                self.get_logger().info(f'executing (episode step {step})')
            self.last_hold = result.hold
        elapsed = time.monotonic() - started
        if result.hold is None:
            self.latencies.append(elapsed)
            self.parts.append({'conversion_ms': conversion_ms,
                               'forward_ms': result.forward_ms - result.ddim_ms,
                               'ddim_ms': result.ddim_ms, 'smoothing_ms': result.smoothing_ms,
                               'publish_ms': (time.monotonic() - publish_started) * 1e3,
                               'tick_ms': elapsed * 1e3, **stamp_ages})
        self.ticks += 1
        if elapsed > 1.0 / self.rate_hz:
            self.overruns += 1
            self.overruns_in_a_row += 1
            if self.overruns_in_a_row == self.values['overrun_warn_ticks']:
                self.get_logger().warn(
                    f'{self.overruns_in_a_row} ticks in a row took longer than the '
                    f'{1e3 / self.rate_hz:.0f} ms period: the episode clock runs slower than '
                    f'the training frame clock, so memory time drifts')
        else:
            self.overruns_in_a_row = 0

    def _publish(self, result: TickResult) -> None:
        """Publish the result's trajectory, if it has one, on the schedule it was planned on
        (smoothing.compensate_latency, smoothing.stamp_trajectories); the controller's clock
        is time.monotonic."""
        if result.trajectory is None:
            return
        elapsed_s, stamped, late = publish_schedule(
            time.monotonic() - result.trajectory_start, result.trajectory.duration,
            self.first_point_s, self.values['smoothing.stamp_trajectories'],
            self.values['smoothing.compensate_latency'], brake=result.hold is not None)
        self.late_publishes += late
        stamp_ns = self.get_clock().now().nanoseconds - round(elapsed_s * 1e9) if stamped else 0
        self.trajectory_pub.publish(trajectory_msg(result.trajectory, self.joints,
                                                   self.first_point_s, elapsed_s, stamp_ns))

    # -- services ------------------------------------------------------------------------------

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        with self.lock:
            self._publish(self.controller.hold(time.monotonic(), 'reset'))
            # The seed is read here, not at start: with one noise stream for every episode,
            # scenes that differ only by their seed would replay the same rollout.
            self.runner.reset(self.pending_instruction,
                              noise_seed=self.get_parameter('seed').value)
            self.pending_instruction = None
            self.controller.reset()
            shift = self._draw_schedule_phase(self.get_parameter('seed').value)
            if self.values['persistence.enabled']:
                self.runner.snapshot(self.persistence)
        response.success = True
        response.message = f'new episode: {self.runner.instruction!r}'
        if shift is not None:
            followed = self.controller.config.execute_ticks - shift
            response.message += f', first chunk followed {followed} ticks'
        self.get_logger().info(response.message)
        return response

    def _draw_schedule_phase(self, seed: int) -> int | None:
        """With draw_schedule_phase, shift the episode's chunk schedule by the seed's draw;
        :return: the shift, None without."""
        if not self.get_parameter('draw_schedule_phase').value:
            return None
        shift = drawn_schedule_shift(seed, self.controller.config.execute_ticks)
        self.controller.shift_schedule(shift)
        return shift

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response
                   ) -> SetBool.Response:
        with self.lock:
            self.controller.enabled = request.data
            if not request.data:
                self._publish(self.controller.hold(time.monotonic(), 'disabled'))
            self._publish_intervention()
        response.success = True
        response.message = 'executing' if request.data else 'holding'
        return response

    def _publish_intervention(self) -> None:
        """Who drives, for an HG-DAgger recording: the operator while the policy is
        disabled."""
        if self.intervention_pub is not None:
            self.intervention_pub.publish(Bool(data=not self.controller.enabled))

    # -- diagnostics ---------------------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        counters = dict(self.controller.counters)
        latencies = sorted(self.latencies)
        times = list(self._tick_times)
        rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and \
            times[-1] > times[0] else 0.0

        def percentile(q: float) -> float:
            if not latencies:
                return 0.0
            return latencies[min(len(latencies) - 1, round(q * (len(latencies) - 1)))] * 1e3

        values = {'tick_rate_hz': round(rate, 2), 'latency_ms_p50': round(percentile(0.5), 2),
                  'latency_ms_p99': round(percentile(0.99), 2), 'overruns': self.overruns,
                  'episode_step': self.runner.step, 'enabled': self.controller.enabled,
                  'holding': self.last_hold or '', 'instruction': self.runner.instruction,
                  'rejected_chunks': counters.get('rejected_chunks', 0),
                  'clamped_targets': counters.get('clamped', 0),
                  'executed_ticks': counters.get('executed', 0),
                  'unpaired_ticks': counters.get('unpaired', 0),
                  'late_publishes': self.late_publishes,
                  **{k: v for k, v in counters.items() if k.startswith(('stale.', 'hold.'))}}
        if self.parts:
            for key in dict.fromkeys(k for p in self.parts for k in p):
                values[f'{key}_mean'] = round(float(np.mean(
                    [p[key] for p in self.parts if key in p])), 3)
        level = DiagnosticStatus.OK if not self.last_hold or self.last_hold == 'disabled' \
            else DiagnosticStatus.WARN
        status = DiagnosticStatus(name=f'{NODE_NAME}: policy', hardware_id='remem_vla',
                                  level=level, message=self.last_hold or 'executing',
                                  values=[KeyValue(key=k, value=str(v))
                                          for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


def _default_task(info) -> str:
    """The training task, when the checkpoint was trained on exactly one."""
    tasks = info.extra.get('tasks', [])
    return tasks[0] if len(tasks) == 1 else ''


def _chunk_msg(chunk: np.ndarray) -> Float64MultiArray:
    msg = Float64MultiArray(data=chunk.reshape(-1).tolist())
    msg.layout.dim = [MultiArrayDimension(label='step', size=chunk.shape[0],
                                          stride=chunk.size),
                      MultiArrayDimension(label='action', size=chunk.shape[1],
                                          stride=chunk.shape[1])]
    return msg


def _image_msg(rgb: np.ndarray, stamp) -> Image:
    msg = Image(height=rgb.shape[0], width=rgb.shape[1], encoding='rgb8', is_bigendian=0,
                step=rgb.shape[1] * 3, data=rgb.tobytes())
    msg.header.stamp = stamp
    return msg


def main(argv: list[str] | None = None) -> int:
    """Run until shutdown; a bad parameter or checkpoint exits 2 with one line naming it."""
    from remem_vla_ros.model.checkpoint import CheckpointError
    # The executor serves inputs, services and diagnostics; the tick has its own thread.
    return run_node(NODE_NAME, PolicyNode, (ParameterError, StartupError, CheckpointError,
                                             ValueError), argv)
