# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""What bag2dataset reads from a recording and how: the profile.

The defaults here are the UR5 + Robotiq 2F-85 + two RealSense setup, cameras named ``wrist`` and
``third_person`` as everywhere in the package; config/bag2dataset/ur5_robotiq_realsense.yaml
spells the same values out as a starting point for other rigs (a test keeps the two equal).
A profile YAML gives any subset of the fields; the CLI's overrides go on top, and only then is
the result validated, so every error names the field to fix. Standard library + yaml only.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

TIME_SOURCES = ('header', 'receive')
STALE_POLICIES = ('cut', 'drop', 'fail')
IMAGE_FORMATS = ('jpeg', 'png')    # how frames are stored (data/image_codec.py)
DEFAULT_IMAGE_FORMAT = 'jpeg'       # 6x smaller than PNG and fast to decode; PNG is lossless


class ProfileError(ValueError):
    """The profile (or a CLI override of it) is invalid; the message names the field."""


@dataclass(frozen=True)
class CameraSource:
    topic: str
    max_age_s: float = 0.1          # staleness bound: the newest frame may be this old


@dataclass(frozen=True)
class GripperSource:
    """The binary gripper state: a joint in joint_states with a threshold and hysteresis, or a
    command topic (std_msgs/Float64MultiArray or Float64; first value, 0 open .. 1 closed)."""

    joint: str | None = 'robotiq_85_left_knuckle_joint'
    threshold: float = 0.4          # rad for a joint (2F-85 closed is 0.79), value for a topic
    hysteresis: float = 0.1         # closes above threshold + h/2, opens below threshold - h/2
    command_topic: str | None = None
    max_age_s: float = math.inf     # commands are sparse and latch


@dataclass(frozen=True)
class BagProfile:
    # name -> source, in model input order; realsense2_camera topics with camera_name set.
    cameras: dict[str, CameraSource] = field(default_factory=lambda: {
        'wrist': CameraSource('/wrist_camera/color/image_raw'),
        'third_person': CameraSource('/third_person_camera/color/image_raw')})
    joint_states_topic: str = '/joint_states'
    joint_names: tuple[str, ...] = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint',
                                    'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint')
    joint_states_max_age_s: float = 0.05
    gripper: GripperSource = field(default_factory=GripperSource)
    instruction: str | None = None          # used when neither the CLI nor a sidecar gives one
    instruction_topic: str | None = '/instruction'   # std_msgs/String; its first message
    episode_marker_topic: str | None = None  # each message there starts a new episode
    # std_msgs/Bool, True while the expert (a teleoperator, a scripted takeover) drives and
    # False while the policy does: HG-DAgger recordings. A bag without it is all expert.
    intervention_topic: str | None = '/intervention'
    fps: float = 10.0
    image_size: int = 256                   # square output side
    image_format: str = DEFAULT_IMAGE_FORMAT
    jpeg_quality: int = 95
    time_source: str = 'header'
    on_stale: str = 'cut'
    robot_type: str = 'ur5_robotiq_2f85'

    def __post_init__(self) -> None:
        def check(ok: bool, message: str) -> None:
            if not ok:
                raise ProfileError(message)

        check(len(self.cameras) >= 1, 'cameras: at least one camera NAME -> topic is needed')
        for name, cam in self.cameras.items():
            check(name.isidentifier() and '/' not in name,
                  f'cameras: {name!r} must be a plain name such as wrist (no "/" or dots)')
            check(cam.topic.startswith('/'), f'cameras.{name}.topic must be absolute, got '
                  f'{cam.topic!r}')
            check(cam.max_age_s > 0, f'cameras.{name}.max_age_s must be > 0')
        check(len(self.joint_names) >= 1 and len(set(self.joint_names)) == len(self.joint_names),
              'joint_names must be unique and non-empty')
        check(self.fps > 0, f'fps must be > 0, got {self.fps}')
        check(16 <= self.image_size <= 4096, f'image_size must be in [16, 4096], got '
              f'{self.image_size}')
        check(self.image_format in IMAGE_FORMATS, f'image_format must be one of '
              f'{IMAGE_FORMATS}, got {self.image_format!r}')
        check(1 <= self.jpeg_quality <= 100, 'jpeg_quality must be in [1, 100]')
        check(self.time_source in TIME_SOURCES, f'time_source must be one of {TIME_SOURCES}, '
              f'got {self.time_source!r}')
        for key in ('instruction_topic', 'episode_marker_topic', 'intervention_topic'):
            topic = getattr(self, key)
            check(topic is None or topic.startswith('/'), f'{key} must be absolute or null, '
                  f'got {topic!r}')
        check(self.on_stale in STALE_POLICIES, f'on_stale must be one of {STALE_POLICIES}, got '
              f'{self.on_stale!r}')
        g = self.gripper
        check((g.joint is None) != (g.command_topic is None),
              'gripper: give exactly one of joint or command_topic')
        check(g.hysteresis >= 0, 'gripper.hysteresis must be >= 0')

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(self.cameras)

    @property
    def state_names(self) -> tuple[str, ...]:
        return (*self.joint_names, 'gripper')


def _build(data: dict[str, Any], where: str) -> BagProfile:
    known = {f.name for f in dataclasses.fields(BagProfile)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ProfileError(f'{where}: unknown field(s) {unknown}; known: {sorted(known)}')
    kwargs = dict(data)
    try:
        cameras = kwargs.get('cameras', {})
        kwargs['cameras'] = {name: CameraSource(**({'topic': c} if isinstance(c, str) else c))
                             for name, c in cameras.items()}
        if 'gripper' in kwargs:
            kwargs['gripper'] = GripperSource(**kwargs['gripper'])
        if 'joint_names' in kwargs:
            kwargs['joint_names'] = tuple(kwargs['joint_names'])
        return BagProfile(**kwargs)
    except TypeError as error:
        raise ProfileError(f'{where}: {error}') from None
    except ProfileError as error:
        raise ProfileError(f'{where}: {error}') from None


def profile_defaults() -> dict[str, Any]:
    """The default profile as the plain mapping a YAML file holds."""
    data = dataclasses.asdict(BagProfile())
    data['joint_names'] = list(data['joint_names'])
    return data


def load_profile(path: str | Path | None = None, overrides: dict[str, Any] | None = None
                 ) -> BagProfile:
    """The defaults, updated by the YAML at ``path`` (if any), then by ``overrides``.

    A file or override that gives ``cameras`` replaces the whole camera set (a rig with other
    cameras must not inherit ours); ``gripper`` fields merge into the defaults' one by one.
    """
    data = profile_defaults()
    layers = []
    if path is not None:
        path = Path(path)
        try:
            loaded = yaml.safe_load(path.read_text()) or {}
        except OSError as error:
            raise ProfileError(f'cannot read profile {path}: {error.strerror}') from None
        except yaml.YAMLError as error:
            raise ProfileError(f'profile {path} is not valid YAML: {error}') from None
        if not isinstance(loaded, dict):
            raise ProfileError(f'profile {path} must be a mapping of fields')
        layers.append(loaded)
    layers.append(overrides or {})
    for layer in layers:
        for key, value in layer.items():
            if key == 'gripper' and isinstance(value, dict):
                base = data.get('gripper', {})
                if 'command_topic' in value and value['command_topic'] and 'joint' not in value:
                    base = {**base, 'joint': None}
                data['gripper'] = {**base, **value}
            else:
                data[key] = value
    return _build(data, str(path) if path is not None else 'profile')
