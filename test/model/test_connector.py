# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The connector's input standardisation (connector.input_norm 'running'): what it computes,
when its statistics move, that it lifts a sliver on a constant vector, and that a checkpoint
keeps it."""
import pytest
import torch

from remem_vla_ros.model.checkpoint import CheckpointInfo, load_checkpoint, save_checkpoint
from remem_vla_ros.model.config import ConfigError, ConnectorConfig
from remem_vla_ros.model.connector import Connector, RunningStandardizer
from remem_vla_ros.model.policy import ReMemVLA
from model_fakes import fake_batch, small_config


def test_the_first_batch_sets_the_statistics_and_later_ones_mix_in_exactly():
    g = torch.Generator().manual_seed(0)
    first = torch.randn(64, 3, 5, generator=g) * 4 + 7
    second = torch.randn(64, 3, 5, generator=g) * 2 - 1
    norm = RunningStandardizer((3, 5), momentum=0.5).train()
    out = norm(first)
    assert torch.allclose(out.mean(0), torch.zeros(3, 5), atol=1e-5)
    assert torch.allclose(out.var(0, unbiased=False), torch.ones(3, 5), atol=1e-4)
    norm(second)
    # Momentum 0.5 over two equal batches: the statistics of both pooled.
    both = torch.cat([first, second])
    assert torch.allclose(norm.mean, both.mean(0), atol=1e-5)
    assert torch.allclose(norm.var, both.var(0, unbiased=False), atol=1e-4)
    # Evaluation reads them and leaves them; training scales by them too (not by the batch).
    before = norm.mean.clone(), norm.var.clone()
    norm.eval()
    expected = (second - before[0]) / (before[1] + norm.eps).sqrt()
    assert torch.allclose(norm(second), expected)
    assert torch.equal(norm.mean, before[0]) and torch.equal(norm.var, before[1])
    assert int(norm.batches) == 2


def _class_gap(input_norm: str) -> float:
    """Two classes of rows: one constant vector of norm ~80, the classes 0.3 % of it apart
    (as the visual cue at the chunk-memory queries), plus small per-sample variation. The
    gap between the classes' mean action features, relative to their norm."""
    torch.manual_seed(0)
    connector = Connector(ConnectorConfig(width=32, layers=2, heads=4, input_norm=input_norm),
                          in_width=16, group_sizes=(4, 4))
    constant = torch.randn(8, 16) * 20
    direction = torch.randn(16)
    direction = direction / direction.norm() * 0.003 * constant.norm(dim=1).mean()
    label = torch.arange(64) % 2
    rows = constant + (2 * label - 1.0)[:, None, None] * direction \
        + 0.001 * constant.norm(dim=1).mean() * torch.randn(64, 8, 16)
    with torch.no_grad():
        connector.train()(rows)                                   # the statistics, then read
        action = connector.eval()(rows)[0].flatten(1)
    gap = action[label == 1].mean(0) - action[label == 0].mean(0)
    return float(gap.norm() / action.norm(dim=1).mean())


def test_standardising_lifts_a_sliver_on_a_constant_vector():
    # Per-token LayerNorm keeps the constant vector, so the classes stay a sliver apart.
    plain, standardised = _class_gap('none'), _class_gap('running')
    assert plain < 0.05
    assert standardised > 10 * plain


def test_a_checkpoint_keeps_the_statistics(tmp_path):
    torch.manual_seed(0)
    policy = ReMemVLA(small_config(**{'connector.input_norm': 'running'}))
    policy.set_normalization({'min': [-2.0] * 6 + [0.0], 'max': [2.0] * 6 + [1.0]})
    losses, _ = policy.compute_loss(fake_batch(policy.config), policy.initial_memory(3))
    losses['loss'].backward()
    assert int(policy.connector.standardize.batches) == 1
    save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(policy.config, fps=10.0))
    loaded, _ = load_checkpoint(tmp_path / 'ckpt')
    assert torch.equal(loaded.connector.standardize.mean, policy.connector.standardize.mean)
    batch = fake_batch(policy.config)
    chunks = [p.eval().sample_actions(batch, p.initial_memory(3),
                                      torch.Generator().manual_seed(1))[0]
              for p in (policy, loaded)]
    assert torch.equal(*chunks)


def test_an_unknown_input_norm_is_refused():
    with pytest.raises(ConfigError, match="connector.input_norm must be one of "
                       r"\['none', 'running'\], got 'batch'"):
        ConnectorConfig(input_norm='batch')
