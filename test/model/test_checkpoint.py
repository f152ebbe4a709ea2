# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Checkpoints: bit-exact round trips (in this process and a fresh one), clear mismatch errors."""
import json
import subprocess
import sys

import pytest
import torch
from safetensors.torch import load_file, save_file

from remem_vla_ros.model.checkpoint import (CheckpointError, CheckpointInfo, load_checkpoint,
                                            read_info, save_checkpoint)
from remem_vla_ros.model.policy import ReMemVLA
from model_fakes import fake_batch, small_config


def trained(name='tiny'):
    torch.manual_seed(0)
    policy = ReMemVLA(small_config(name))
    policy.set_normalization({'min': [-2.0] * 6 + [0.0], 'max': [2.0] * 6 + [1.0]})
    optimizer = torch.optim.AdamW(policy.trainable_parameters(), lr=1e-2)
    memory = policy.initial_memory(3)
    for _ in range(2):
        losses, memory = policy.compute_loss(fake_batch(policy.config), memory)
        optimizer.zero_grad()
        losses['loss'].backward()
        optimizer.step()
    return policy


def outputs(policy):
    batch = fake_batch(policy.config)
    memory = policy.initial_memory(3)
    chunks = []
    for _ in range(4):
        chunk, memory, extras = policy.sample_actions(batch, memory,
                                                      torch.Generator().manual_seed(3),
                                                      return_pop=True)
        chunks.append(chunk)
    return torch.stack(chunks), extras['pop'], memory.frame


def test_round_trip_is_bit_identical(tmp_path, backbone_preset):
    policy = trained(backbone_preset)
    save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(policy.config, fps=10.0))
    loaded, info = load_checkpoint(tmp_path / 'ckpt')
    for a, b in zip(outputs(policy.eval()), outputs(loaded)):
        assert torch.equal(a, b)
    assert info.camera_names == ('wrist', 'third_person') and info.fps == 10.0
    data = json.loads((tmp_path / 'ckpt' / 'config.json').read_text())
    assert data['normalization']['action']['max'][6] == 1.0
    assert data['backbone']['id'] == policy.config.backbone.identity


def test_a_fresh_process_reproduces_the_outputs(tmp_path):
    policy = trained()
    save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(policy.config))
    torch.save(outputs(policy.eval())[0], tmp_path / 'expected.pt')
    code = f'''
import sys, torch
sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
from test_checkpoint import outputs
from remem_vla_ros.model.checkpoint import load_checkpoint
policy, _ = load_checkpoint({str(tmp_path / 'ckpt')!r})
assert torch.equal(outputs(policy)[0], torch.load({str(tmp_path / 'expected.pt')!r}))
'''
    subprocess.run([sys.executable, '-c', code], check=True)


def test_mismatches_name_the_field(tmp_path):
    policy = trained()
    save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(policy.config, fps=10.0))
    info = read_info(tmp_path / 'ckpt')
    info.check_matches(camera_names=('wrist', 'third_person'), fps=10.0, action_dim=7)
    with pytest.raises(CheckpointError, match='camera_names'):
        info.check_matches(camera_names=('third_person', 'wrist'))
    with pytest.raises(CheckpointError, match='joint_names'):
        info.check_matches(joint_names=('a', 'b'))
    with pytest.raises(CheckpointError, match='fps is 10.0 but 30.0'):
        info.check_matches(fps=30.0)
    with pytest.raises(CheckpointError, match='action_dim'):
        info.check_matches(action_dim=8)
    with pytest.raises(CheckpointError, match='backbone'):
        info.check_matches(backbone='qwen3vl:Qwen/Qwen3-VL-2B-Instruct')


def test_broken_checkpoints_are_clear_errors(tmp_path):
    policy = trained()
    ckpt = tmp_path / 'ckpt'
    save_checkpoint(policy, ckpt, CheckpointInfo(policy.config))
    with pytest.raises(CheckpointError, match='config.json not found'):
        load_checkpoint(tmp_path)
    # Weights of a different shape than config.json describes.
    tensors = load_file(str(ckpt / 'model.safetensors'))
    tensors['action_queries'] = torch.zeros(9, 64)
    save_file(tensors, str(ckpt / 'model.safetensors'))
    with pytest.raises(CheckpointError, match="wrong shape.*action_queries"):
        load_checkpoint(ckpt)
    # config.json edited by hand: the hash no longer matches.
    data = json.loads((ckpt / 'config.json').read_text())
    data['model']['memory']['frame_beta'] = 0.9
    (ckpt / 'config.json').write_text(json.dumps(data))
    with pytest.raises(CheckpointError, match='config_hash'):
        load_checkpoint(ckpt)
    (ckpt / 'config.json').write_text('{not json')
    with pytest.raises(CheckpointError, match='not valid JSON'):
        load_checkpoint(ckpt)
    # A pickle where the weights should be is refused, never unpickled.
    save_checkpoint(policy, ckpt, CheckpointInfo(policy.config))
    torch.save(policy.state_dict(), ckpt / 'model.safetensors')
    with pytest.raises(CheckpointError, match='unreadable'):
        load_checkpoint(ckpt)


def test_a_checkpoint_from_before_a_new_config_field_still_loads(tmp_path):
    """An older version saved its config without a field added since (which takes its
    default): the stored hash is of what was stored, so the checkpoint loads, bit-identical."""
    from remem_vla_ros.model.config import config_hash
    policy = trained()
    ckpt = tmp_path / 'ckpt'
    save_checkpoint(policy, ckpt, CheckpointInfo(policy.config))
    data = json.loads((ckpt / 'config.json').read_text())
    del data['model']['action_head']['noise_samples']          # as an older version wrote it
    data['backbone']['config_hash'] = config_hash(data['model'])
    (ckpt / 'config.json').write_text(json.dumps(data))
    loaded, info = load_checkpoint(ckpt)
    assert info.config.action_head.noise_samples == 1
    for name, tensor in policy.state_dict().items():
        assert torch.equal(tensor, loaded.state_dict()[name]), name


def test_a_relative_frame_checkpoint_round_trips_its_per_step_stats(tmp_path):
    torch.manual_seed(0)
    policy = ReMemVLA(small_config(**{'use_state': True, 'action_frame': 'relative'}))
    K = policy.config.action_head.chunk_size
    policy.set_normalization({'min': [[-0.1 * (k + 1)] * 6 + [0.0] for k in range(K)],
                              'max': [[0.1 * (k + 1)] * 6 + [1.0] for k in range(K)]},
                             {'min': [-2.0] * 6 + [0.0], 'max': [2.0] * 6 + [1.0]})
    save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(policy.config, fps=10.0))
    loaded, _ = load_checkpoint(tmp_path / 'ckpt')
    for a, b in zip(outputs(policy.eval()), outputs(loaded)):
        assert torch.equal(a, b)
    assert loaded.action_normalizer.high.shape == (K, 7)
