# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""fast-mode closed-loop evaluation: the expert through the JTC emulation solves the task, the
memoryless oracle is at chance, a checkpoint runs through PolicyRunner + PolicyController."""
import json
import math

import torch

from remem_vla_ros.cli.main import main
from remem_vla_ros.model.checkpoint import CheckpointInfo, save_checkpoint
from remem_vla_ros.model.config import preset
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.sim.evaluation import evaluate, wilson_interval
from remem_vla_ros.sim.tasks import CHANCE, HOME
from remem_vla_ros.sim.ur5_kinematics import UR_JOINT_NAMES


def test_the_expert_solves_the_task_through_the_controller(tmp_path, capsys):
    assert main(['eval', '--policy', 'expert', '--task', 'spatial', '--episodes', '6',
                 '--json', str(tmp_path / 'expert.json'), '--no-progress']) == 0
    result = json.loads((tmp_path / 'expert.json').read_text())
    assert result['success_rate'] == 1.0 and len(result['outcomes']) == 6
    assert (tmp_path / 'expert.png').stat().st_size > 0


def test_the_memoryless_oracle_is_at_chance():
    result = evaluate('spatial', 60, 'memoryless-oracle', progress=False)
    chance = CHANCE['spatial']
    assert abs(result['success_rate'] - chance) < 3 * math.sqrt(chance * (1 - chance) / 60)
    causes = {o['cause'] for o in result['outcomes'] if not o['success']}
    # Every failure is the one memory decides: the block went back to the wrong pad.
    assert causes and causes <= {'block not back on the left pad',
                                 'block not back on the middle pad',
                                 'block not back on the right pad'}


def test_a_checkpoint_runs_closed_loop(tmp_path):
    torch.manual_seed(0)
    config = preset('tiny').replace(**{'action_head.sample_steps': 2})
    policy = ReMemVLA(config)
    low, high = [*(HOME - 0.02), 0.0], [*(HOME + 0.02), 1.0]
    policy.set_normalization({'min': low, 'max': high}, {'min': low, 'max': high})
    path = save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(
        config, joint_names=UR_JOINT_NAMES, extra={'image_size': 256}))
    from remem_vla_ros.inference.runner import PolicyRunner
    from remem_vla_ros.sim.evaluation import run_episode
    outcome = run_episode('spatial', 0, 'checkpoint', runner=PolicyRunner(path),
                          max_duration_s=2.0)
    assert outcome.success is False and outcome.cause == 'block never placed at the centre'


def test_wilson_interval():
    low, high = wilson_interval(10, 10)
    assert 0.69 < low < 0.73 and high == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
