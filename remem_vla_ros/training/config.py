# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Training configuration: a YAML preset (config/train/) plus ``key=value`` overrides.

Standard library + yaml only, so ``remem-vla train --help`` and config errors need no torch.
Keys of the model config are overridden as ``model.<field>`` (e.g. ``model.memory.levels=frame``)
on top of the named model preset.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from remem_vla_ros.model.config import ConfigError, PolicyConfig, preset


class TrainConfigError(ValueError):
    """An invalid training config or override; the message names the key."""


@dataclass(frozen=True)
class TrainConfig:
    dataset: str = ''                    # LeRobot v3.0 directory
    out: str = ''                        # run directory: checkpoints, metrics, final model
    model_preset: str = 'tiny'
    model: dict[str, Any] = field(default_factory=dict)   # dotted overrides of the preset
    steps: int = 1000
    batch_size: int = 8                  # slots in total, across all ranks
    lr: float = 5e-5
    lr_min: float = 1e-7                 # cosine decays lr -> lr_min over ``steps``
    warmup_steps: int = 0
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    keyframe_weight: float = 1.0         # action-loss weight of departure keyframes (1: uniform)
    keyframe_follow: int = 0             # frames after each keyframe weighted as it is (the
                                         # move's start, data/keyframes.py); 0: keyframes only
    policy_action_weight: float = 0.0    # action-loss weight factor of frames the policy drove
                                         # (before a takeover; is_expert_action): 0 = HG-DAgger
    start_slots: int = 0                 # extra slots walking only episodes' first frames
    start_frames: int = 10               # first frames a start slot walks (1 s at 10 Hz)
    stagger_slots: bool = True           # slot i first walks i/B of an episode: phases spread
    replay_frames: int = 0               # >0: the loss draws frames from a ring of the last N
                                         # walked (training/replay.py); 0: the walked frames
    image_noise: float = 0.0             # std, grey levels, of pixel noise on the input frames
                                         # (training/augmentation.py); 0: off
    seed: int = 0
    device: str = 'auto'                 # auto: cuda if available, else cpu
    prefetch_workers: int = 2            # threads decoding frames ahead
    prefetch_frames: int = 4             # frames decoded ahead per slot
    log_every: int = 10
    checkpoint_every: int = 500
    val_episodes: int = 0                # held out for open-loop validation (0: none)
    val_every: int = 500
    val_max_frames: int = 100            # per held-out episode, from its start
    tensorboard: bool = False
    resume: bool = False                 # continue from the latest checkpoint in ``out``
    init: str = ''                       # start from this checkpoint's weights (fine-tune):
                                         # fresh optimizer, schedule and stream; '' = none
    progress: bool = True

    def __post_init__(self) -> None:
        def check(ok: bool, message: str) -> None:
            if not ok:
                raise TrainConfigError(message)

        check(self.steps >= 1, f'steps must be >= 1, got {self.steps}')
        check(self.batch_size >= 1, f'batch_size must be >= 1, got {self.batch_size}')
        check(0 < self.lr_min <= self.lr, f'need 0 < lr_min <= lr, got {self.lr_min}, {self.lr}')
        check(self.keyframe_weight >= 1,
              f'keyframe_weight must be >= 1 (1: uniform), got {self.keyframe_weight}')
        check(self.keyframe_follow >= 0,
              f'keyframe_follow must be >= 0 frames, got {self.keyframe_follow}')
        check(math.isfinite(self.policy_action_weight) and 0 <= self.policy_action_weight <= 1,
              f'policy_action_weight must be in [0, 1] (0: the expert\'s actions alone), got '
              f'{self.policy_action_weight}')
        check(self.replay_frames >= 0,
              f'replay_frames must be >= 0 (0: off), got {self.replay_frames}')
        check(math.isfinite(self.image_noise) and self.image_noise >= 0,
              f'image_noise must be >= 0 grey levels (0: off), got {self.image_noise}')
        check(self.start_slots >= 0 and self.start_frames >= 1,
              f'need start_slots >= 0 and start_frames >= 1, got {self.start_slots}, '
              f'{self.start_frames}')
        check(self.warmup_steps >= 0 and self.grad_clip > 0, 'warmup_steps >= 0, grad_clip > 0')
        check(self.log_every >= 1 and self.checkpoint_every >= 1 and self.val_every >= 1,
              'log_every, checkpoint_every and val_every must be >= 1')
        check(self.val_episodes >= 0 and self.val_max_frames >= 1,
              'val_episodes >= 0 and val_max_frames >= 1')
        check(self.prefetch_workers >= 1 and self.prefetch_frames >= 1,
              'prefetch_workers and prefetch_frames must be >= 1')
        check(not (self.init and self.resume),
              'init=DIR starts a new run from a checkpoint\'s weights, resume=true continues '
              'this one: give one or the other')
        try:
            self.policy_config()
        except ConfigError as error:
            raise TrainConfigError(f'model: {error}') from None

    def policy_config(self) -> PolicyConfig:
        return preset(self.model_preset).replace(**self.model)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _parse_value(text: str) -> Any:
    """A CLI value as YAML reads it: 8 -> int, 5e-5 -> float, true -> bool, else the string."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    # YAML 1.1 reads 5e-5 as a string; numbers with an exponent are meant as floats.
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def load_train_config(path: str | Path | None, overrides: list[str] = ()) -> TrainConfig:
    """The preset at ``path`` (None: all defaults) with ``key=value`` overrides applied."""
    data: dict[str, Any] = {}
    if path is not None:
        try:
            data = yaml.safe_load(Path(path).read_text()) or {}
        except OSError as error:
            raise TrainConfigError(f'cannot read {path}: {error.strerror}') from None
        except yaml.YAMLError as error:
            raise TrainConfigError(f'{path} is not valid YAML: {error}') from None
    data = dict(data)
    data['model'] = dict(data.get('model') or {})
    for item in overrides:
        key, sep, text = item.partition('=')
        if not sep or not key:
            raise TrainConfigError(f'override {item!r}: expected key=value, e.g. steps=100')
        if key.startswith('model.'):
            data['model'][key[len('model.'):]] = _parse_value(text)
        else:
            data[key] = _parse_value(text)
    fields = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = [k for k in data if k not in fields]
    if unknown:
        close = difflib.get_close_matches(unknown[0], fields, n=1)
        hint = f' (did you mean {close[0]!r}?)' if close else ''
        raise TrainConfigError(f'unknown training key {unknown[0]!r}{hint}')
    try:
        return TrainConfig(**data)
    except TypeError as error:
        raise TrainConfigError(str(error)) from None
