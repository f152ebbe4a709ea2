# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Checkpoints: a directory with config.json and model.safetensors; loading never unpickles.

config.json carries everything a deployment must agree with: the model config, the frame rate the
memory was trained at, the chunk size, camera names in input order, joint names, the action
space, the normalisation stats and the backbone's identity and config hash. model.safetensors
holds every learnable tensor and buffer, and the frozen backbone too when it is a seeded random
init (tiny, or a random Qwen3-VL) so a reload is exact; pretrained backbone weights come from
``backbone.pretrained`` instead and are not copied.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from remem_vla_ros.model.config import config_hash, ConfigError, PolicyConfig

FORMAT = 'remem_vla_ros.checkpoint/1'
CONFIG_FILE = 'config.json'
WEIGHTS_FILE = 'model.safetensors'
DEFAULT_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
                  'wrist_2_joint', 'wrist_3_joint')


class CheckpointError(RuntimeError):
    """A checkpoint is missing, malformed or does not match what it is used with."""


@dataclass(frozen=True)
class CheckpointInfo:
    """What a checkpoint promises its user, besides the weights."""

    config: PolicyConfig
    fps: float = 10.0
    joint_names: tuple[str, ...] = DEFAULT_JOINTS
    normalization: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)   # e.g. the training recipe, commit

    @property
    def camera_names(self) -> tuple[str, ...]:
        return self.config.camera_names

    @property
    def chunk_size(self) -> int:
        return self.config.action_head.chunk_size

    def to_json(self) -> dict[str, Any]:
        c = self.config
        return {
            'format': FORMAT,
            'model': c.to_dict(),
            'fps': self.fps,
            'chunk_size': self.chunk_size,
            'camera_names': list(c.camera_names),
            'joint_names': list(self.joint_names),
            'action_space': {'dim': c.action_dim,
                             'names': [*self.joint_names, 'gripper'],
                             'joints': 'absolute positions, rad',
                             'gripper': 'binary, 0 = open, 1 = closed'},
            'normalization': self.normalization,
            'backbone': {'kind': c.backbone.kind, 'id': c.backbone.identity,
                         'config_hash': c.hash()},
            'extra': self.extra,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any], where: str) -> CheckpointInfo:
        if data.get('format') != FORMAT:
            raise CheckpointError(f'{where}: format {data.get("format")!r} is not {FORMAT!r}')
        try:
            config = PolicyConfig.from_dict(data['model'])
        except (KeyError, ConfigError) as error:
            raise CheckpointError(f'{where}: invalid model config: {error}') from None
        info = cls(config=config, fps=float(data['fps']),
                   joint_names=tuple(data['joint_names']),
                   normalization=data.get('normalization', {}), extra=data.get('extra', {}))
        # The redundant top-level fields are for people and tools; they must agree.
        for name, value in (('camera_names', list(config.camera_names)),
                            ('chunk_size', config.action_head.chunk_size)):
            if data.get(name) != value:
                raise CheckpointError(f'{where}: {name} {data.get(name)!r} disagrees with the '
                                      f'model config ({value!r})')
        if data.get('backbone', {}).get('config_hash') != config_hash(data['model']):
            raise CheckpointError(f'{where}: backbone.config_hash does not match the model '
                                  f'config (edited by hand?)')
        return info

    def check_matches(self, *, camera_names: tuple[str, ...] | None = None,
                      joint_names: tuple[str, ...] | None = None, action_dim: int | None = None,
                      fps: float | None = None, state_dim: int | None = None,
                      backbone: str | None = None) -> None:
        """Raise one CheckpointError naming the first field that differs from the given ones."""
        ours = {'camera_names': tuple(self.camera_names), 'joint_names': tuple(self.joint_names),
                'action_dim': self.config.action_dim, 'fps': self.fps,
                'state_dim': self.config.state_dim, 'backbone': self.config.backbone.identity}
        theirs = {'camera_names': None if camera_names is None else tuple(camera_names),
                  'joint_names': None if joint_names is None else tuple(joint_names),
                  'action_dim': action_dim, 'fps': fps, 'state_dim': state_dim,
                  'backbone': backbone}
        for name, value in theirs.items():
            if value is None:
                continue
            if (abs(value - ours[name]) > 1e-9) if name == 'fps' else value != ours[name]:
                raise CheckpointError(f'checkpoint {name} is {ours[name]!r} but {value!r} was '
                                      f'given; use a checkpoint trained for {value!r} or '
                                      f'configure {name} to match')


def save_checkpoint(policy, directory: str | os.PathLike, info: CheckpointInfo) -> Path:
    """Write config.json and model.safetensors into ``directory`` (created; files replaced
    atomically so a crash never leaves a half-written checkpoint under the final names)."""
    from safetensors.torch import save_file

    if info.config != policy.config:
        raise CheckpointError('CheckpointInfo.config is not the policy\'s config')
    path = Path(directory)
    path.mkdir(parents=True, exist_ok=True)
    normalization = {'action': policy.action_normalizer.stats(),
                     'state': policy.state_normalizer.stats()}
    info = CheckpointInfo(config=info.config, fps=info.fps, joint_names=info.joint_names,
                          normalization=normalization, extra=info.extra)
    tensors = {name: t.detach().cpu().contiguous() for name, t in policy.state_dict().items()
               if name not in external_weights(policy)}
    tmp_weights, tmp_config = path / (WEIGHTS_FILE + '.tmp'), path / (CONFIG_FILE + '.tmp')
    save_file(tensors, str(tmp_weights), metadata={'format': FORMAT})
    tmp_config.write_text(json.dumps(info.to_json(), indent=2) + '\n')
    os.replace(tmp_weights, path / WEIGHTS_FILE)
    os.replace(tmp_config, path / CONFIG_FILE)
    return path


def read_info(directory: str | os.PathLike) -> CheckpointInfo:
    """config.json only: cheap, no torch; what a node validates its parameters against."""
    path = Path(directory)
    config_path = path / CONFIG_FILE
    if not config_path.is_file():
        raise CheckpointError(f'{path} is not a checkpoint: {CONFIG_FILE} not found')
    try:
        data = json.loads(config_path.read_text())
    except json.JSONDecodeError as error:
        raise CheckpointError(f'{config_path}: not valid JSON ({error})') from None
    try:
        return CheckpointInfo.from_json(data, str(config_path))
    except (KeyError, TypeError, ValueError) as error:
        raise CheckpointError(f'{config_path}: missing or invalid field {error}') from None


def load_checkpoint(directory: str | os.PathLike, device: str = 'cpu'):
    """Build the policy from config.json and fill it from model.safetensors.

    :return: (policy in eval mode on ``device``, CheckpointInfo).
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    from remem_vla_ros.model.policy import ReMemVLA

    path = Path(directory)
    info = read_info(path)
    weights_path = path / WEIGHTS_FILE
    if not weights_path.is_file():
        raise CheckpointError(f'{path}: {WEIGHTS_FILE} not found')
    try:
        tensors = load_file(str(weights_path))
    except (SafetensorError, OSError) as error:
        raise CheckpointError(f'{weights_path}: unreadable ({error})') from None
    try:
        # A tiny backbone's weights, pretrained or seeded, are in model.safetensors: the
        # pretraining directory named in the config need not exist where the checkpoint loads.
        policy = ReMemVLA(info.config, load_pretrained=False)
    except ConfigError as error:
        raise CheckpointError(f'{path}: {error}') from None
    expected = {name: t for name, t in policy.state_dict().items()
                if name not in external_weights(policy)}
    missing = sorted(set(expected) - set(tensors))
    unexpected = sorted(set(tensors) - set(expected))
    wrong = sorted(name for name in set(expected) & set(tensors)
                   if tuple(expected[name].shape) != tuple(tensors[name].shape))
    if missing or unexpected or wrong:
        raise CheckpointError(f'{weights_path} does not fit config.json: missing '
                              f'{missing[:5]}, unexpected {unexpected[:5]}, wrong shape '
                              f'{[(n, tuple(tensors[n].shape)) for n in wrong[:5]]}')
    norm = info.normalization
    if 'action' in norm:
        policy.set_normalization(norm['action'], norm.get('state'))
    policy.load_state_dict(tensors, strict=False)
    return policy.to(device).eval(), info


def external_weights(policy) -> set[str]:
    """State-dict keys that come from ``backbone.pretrained`` rather than the checkpoint."""
    if policy.config.backbone.kind == 'qwen3vl' and policy.config.backbone.pretrained:
        return {name for name in policy.state_dict() if name.startswith('backbone.')}
    return set()
