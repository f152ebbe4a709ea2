# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla probe --decision-tick: per stage, can a linear read-out name the start pad?"""
import json

import numpy as np
import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.experiments.readout_probe import held_out_accuracy, noise_share
from tiny_checkpoint import tiny_checkpoint


def test_the_read_out_finds_a_signal_and_keeps_noise_at_chance():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(3), 10)
    means = rng.normal(size=(3, 200)) * 0.3            # a class offset in every feature
    assert held_out_accuracy(rng.normal(size=(30, 200)) + means[labels], labels) > 0.9
    # Pure noise stays near chance (a centring leak made it 100 %), and so does a constant.
    for seed in range(4):
        noise = np.random.default_rng(seed).normal(size=(30, 200))
        assert held_out_accuracy(noise, labels) <= 0.5
    assert held_out_accuracy(np.ones((30, 5)), labels) == 10 / 30
    with pytest.raises(ValueError, match='as many episodes of every class'):
        held_out_accuracy(np.ones((5, 2)), np.array([0, 0, 1, 1, 1]))


def test_at_the_first_tick_only_what_sees_the_image_names_the_pad(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '0',
                 '--per-pad', '2', '--no-progress']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['episodes'] == 6 and report['chance'] == 0.333
    accuracy = report['pad_held_out_accuracy']
    # Before the first update both memory states are the same for every episode...
    assert accuracy['frame_memory_state'] == accuracy['chunk_memory_state'] == 0.333
    # ...while the first frames of one pad are identical (no perturbation yet) and differ
    # from the other pads' in the block: every stage that sees the image separates them.
    for stage in ('backbone_action_rows', 'connector_action_features', 'action_condition'):
        assert accuracy[stage] == 1.0, stage
    chunk = report['chunk_end_joint0']
    assert chunk['noise_draws'] == 4 and 0.0 <= chunk['noise_share_of_variance'] <= 1.0
    assert set(chunk['mean_per_pad']) == {'left', 'middle', 'right'}


def test_a_tick_past_the_episode_is_a_clear_error(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '100000',
                 '--per-pad', '2', '--no-progress']) == 1
    assert 'is past the episode' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '5',
                 '--per-pad', '1', '--no-progress']) == 1
    assert 'at least 2 episodes per pad' in capsys.readouterr().err


def test_the_noise_share_tells_a_noise_driven_chunk_from_an_episode_driven_one():
    rng = np.random.default_rng(0)
    by_episode = np.repeat(rng.normal(size=(30, 1)), 4, axis=1)      # the same for every draw
    by_noise = np.repeat(rng.normal(size=(1, 4)), 30, axis=0)        # the same in every episode
    assert noise_share(by_episode) == 0.0
    assert abs(noise_share(by_noise) - 1.0) < 1e-12
    assert 0.3 < noise_share(by_episode + by_noise) < 0.7
    assert noise_share(np.zeros((3, 4))) == 0.0
