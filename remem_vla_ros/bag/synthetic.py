# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Synthetic teleoperation recordings written with rosbags, for tests and benchmarks.

A bag the way ``ros2 bag record`` leaves one on a UR5 + Robotiq + two RealSense rig: cameras at
30 Hz with header stamps ahead of the receive time by a transport latency, with jitter and an
optional dropped stretch; /joint_states at 125 or 500 Hz with the gripper joint in it and the
joints in a driver-specific order plus extra joints; an instruction on /instruction. Joint
positions follow known smooth functions of time, so a test can check the dataset exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ARM_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint')
GRIPPER_JOINT = 'robotiq_85_left_knuckle_joint'


@dataclass
class Recording:
    """What to write; times in seconds from the bag start."""

    duration_s: float = 6.0
    camera_hz: float = 30.0
    joint_states_hz: float = 125.0
    cameras: dict[str, str] = field(default_factory=lambda: {
        'wrist': '/wrist_camera/color/image_raw',
        'third_person': '/third_person_camera/color/image_raw'})
    compressed: bool = False          # CompressedImage instead of raw Image
    compressed_format: str = 'jpeg'   # or 'png'
    bag_version: int = 9              # rosbag2 metadata version: 9 (Jazzy) or 8 (Iron)
    encoding: str = 'rgb8'
    width: int = 320
    height: int = 240
    camera_latency_s: float = 0.03    # receive time - header stamp
    jitter_s: float = 0.002
    drop: tuple[float, float] | None = None   # no camera frames in [start, end)
    gripper_close_s: float = 2.0      # the gripper closes here...
    gripper_open_s: float = 4.5       # ...and opens here
    instruction: str | None = 'put the block back'
    storage: str = 'mcap'             # 'mcap' or 'sqlite3'
    # Variations for tests of bad or unusual input:
    resize_at_s: float | None = None  # cameras switch to half size from here on
    stamps_back_at_s: float | None = None   # one wrist frame stamped 0.5 s in the past here
    markers_s: tuple[float, ...] = ()       # episode-marker messages (std_msgs/String)
    gripper_commands: bool = False    # also /gripper_controller/commands at close/open
    # (time, the expert drives) on /intervention (std_msgs/Bool): an HG-DAgger takeover
    interventions_s: tuple[tuple[float, bool], ...] = ()
    intervention_type: str = 'std_msgs/msg/Bool'   # another type: a bad bag
    seed: int = 0
    start_ns: int = 1_700_000_000_000_000_000


def joint_positions(t: float) -> np.ndarray:
    """The six arm joints at time t: distinct smooth motions, rad."""
    i = np.arange(6)
    return 0.3 * np.sin(0.5 * t * (1 + 0.2 * i) + i) + np.array(
        [0.0, -1.57, 1.57, -1.57, -1.57, 0.0])


def gripper_position(t: float, rec: Recording) -> float:
    """Finger joint, rad: 0 open, 0.79 closed, moving over 0.6 s as the 2F-85 does."""
    def ramp(x: float) -> float:
        return min(max(x / 0.6, 0.0), 1.0)
    return 0.7929 * (ramp(t - rec.gripper_close_s) - ramp(t - rec.gripper_open_s))


def camera_frame(name: str, t: float, rec: Recording) -> np.ndarray:
    """An RGB frame whose content encodes the camera and time (a moving bar over a gradient)."""
    h, w = rec.height, rec.width
    y, x = np.mgrid[0:h, 0:w]
    base = 60 if name == 'wrist' else 160
    img = np.stack([np.full((h, w), base), (x * 255 // w), (y * 255 // h)], -1)
    bar = int((t * 40) % w)
    img[:, bar:bar + 8] = 255
    return img.astype(np.uint8)


def _stamp(ns: int):
    Time = TYPESTORE.types['builtin_interfaces/msg/Time']
    Header = TYPESTORE.types['std_msgs/msg/Header']
    return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                  frame_id='')


def image_message(rgb: np.ndarray, stamp_ns: int, rec: Recording):
    if rec.compressed:
        png = rec.compressed_format == 'png'
        ok, buf = cv2.imencode('.png' if png else '.jpg', cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                               [] if png else [cv2.IMWRITE_JPEG_QUALITY, 90])
        return TYPESTORE.types['sensor_msgs/msg/CompressedImage'](
            header=_stamp(stamp_ns), format=f'rgb8; {rec.compressed_format} compressed bgr8',
            data=np.frombuffer(buf.tobytes(), dtype=np.uint8)), \
            'sensor_msgs/msg/CompressedImage'
    if rec.encoding == 'rgb8':
        data, channels = rgb, 3
    elif rec.encoding == 'bgr8':
        data, channels = rgb[..., ::-1], 3
    elif rec.encoding == 'mono8':
        data, channels = rgb[..., 0], 1
    else:   # anything else is written as 16-bit depth-like data, to test rejection
        data, channels = rgb[..., 0].astype(np.uint16), 2
    h, w = rgb.shape[:2]
    return TYPESTORE.types['sensor_msgs/msg/Image'](
        header=_stamp(stamp_ns), height=h, width=w, encoding=rec.encoding, is_bigendian=0,
        step=w * channels, data=np.ascontiguousarray(data).reshape(-1).view(np.uint8)), \
        'sensor_msgs/msg/Image'


def write_recording(path: str | Path, rec: Recording | None = None) -> Path:
    """Write one bag directory at ``path`` (must not exist). :return: the path."""
    rec = rec or Recording()
    rng = np.random.default_rng(rec.seed)
    path = Path(path)
    plugin = StoragePlugin.MCAP if rec.storage == 'mcap' else StoragePlugin.SQLITE3
    events = []   # (receive ns, topic, msgtype, message)
    ns = rec.start_ns
    for name, topic in rec.cameras.items():
        for k in range(int(rec.duration_s * rec.camera_hz)):
            t = k / rec.camera_hz
            if rec.drop and rec.drop[0] <= t < rec.drop[1]:
                continue
            stamp = ns + int((t + rng.uniform(-rec.jitter_s, rec.jitter_s)) * 1e9)
            frame = camera_frame(name, t, rec)
            if rec.resize_at_s is not None and t >= rec.resize_at_s:
                frame = frame[::2, ::2]
            receive = stamp + int(rec.camera_latency_s * 1e9)
            if rec.stamps_back_at_s is not None and name == 'wrist' and \
                    abs(t - rec.stamps_back_at_s) < 0.5 / rec.camera_hz:
                stamp -= 500_000_000   # received in order, stamped out of order
            msg, msgtype = image_message(frame, stamp, rec)
            events.append((receive, topic, msgtype, msg))
    JointState = TYPESTORE.types['sensor_msgs/msg/JointState']
    # The UR driver publishes its joints in its own order (not ours), plus extra joints.
    names = ['elbow_joint', 'shoulder_lift_joint', 'shoulder_pan_joint', 'wrist_1_joint',
             'wrist_2_joint', 'wrist_3_joint', GRIPPER_JOINT, 'robotiq_85_right_knuckle_joint']
    order = [ARM_JOINTS.index(n) for n in names[:6]]
    for k in range(int(rec.duration_s * rec.joint_states_hz)):
        t = k / rec.joint_states_hz
        q = joint_positions(t)[order]
        g = gripper_position(t, rec)
        stamp = ns + int(t * 1e9)
        msg = JointState(header=_stamp(stamp), name=names,
                         position=np.array([*q, g, g], dtype=np.float64),
                         velocity=np.zeros(8), effort=np.zeros(8))
        events.append((stamp + 1_000_000, '/joint_states', 'sensor_msgs/msg/JointState', msg))
    if rec.instruction is not None:
        events.append((ns, '/instruction', 'std_msgs/msg/String',
                       TYPESTORE.types['std_msgs/msg/String'](data=rec.instruction)))
    String = TYPESTORE.types['std_msgs/msg/String']
    for t in rec.markers_s:
        events.append((ns + int(t * 1e9), '/episode_marker', 'std_msgs/msg/String',
                       String(data='start')))
    for t, expert in rec.interventions_s:
        message = TYPESTORE.types['std_msgs/msg/Bool'](data=expert) \
            if rec.intervention_type == 'std_msgs/msg/Bool' else String(data=str(expert))
        events.append((ns + int(t * 1e9), '/intervention', rec.intervention_type, message))
    if rec.gripper_commands:
        Command = TYPESTORE.types['std_msgs/msg/Float64MultiArray']
        Layout = TYPESTORE.types['std_msgs/msg/MultiArrayLayout']
        for t, value in ((rec.gripper_close_s, 1.0), (rec.gripper_open_s, 0.0)):
            events.append((ns + int(t * 1e9), '/gripper_controller/commands',
                           'std_msgs/msg/Float64MultiArray',
                           Command(layout=Layout(dim=[], data_offset=0),
                                   data=np.array([value]))))
    events.sort(key=lambda e: e[0])
    with Writer(path, version=rec.bag_version, storage_plugin=plugin) as writer:
        connections = {}
        for receive, topic, msgtype, msg in events:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            writer.write(connections[topic], receive, TYPESTORE.serialize_cdr(msg, msgtype))
    return path

