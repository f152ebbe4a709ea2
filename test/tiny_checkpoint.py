# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""A tiny random-weight checkpoint for closed-loop tests on the simulated table."""
import torch

from remem_vla_ros.model.checkpoint import CheckpointInfo, save_checkpoint
from remem_vla_ros.model.config import preset
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.sim.tasks import HOME
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES


def tiny_checkpoint(path, spread_rad: float = 0.02, **overrides):
    """Normalisation puts every chunk target within ``spread_rad`` of HOME (safe motions).
    :param overrides: dotted config keys, e.g. ``{'backbone.pretrained': DIR}``."""
    torch.manual_seed(0)
    config = preset('tiny').replace(**{'action_head.sample_steps': 2, **overrides})
    policy = ReMemVLA(config)
    low, high = [*(HOME - spread_rad), 0.0], [*(HOME + spread_rad), 1.0]
    policy.set_normalization({'min': low, 'max': high}, {'min': low, 'max': high})
    return save_checkpoint(policy, path, CheckpointInfo(
        config, joint_names=UR_JOINT_NAMES, extra={'image_size': 256}))
