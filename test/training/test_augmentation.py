# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Pixel noise: its size, its clipping, its refusals, and where the trainer applies it."""
import pytest
import torch

from remem_vla_ros.model.heads import resize
from remem_vla_ros.training.augmentation import add_pixel_noise
from remem_vla_ros.training.config import TrainConfigError, load_train_config
from remem_vla_ros.training.trainer import Trainer
from test_trainer import config, dataset, record_compute_loss  # noqa: F401  (dataset: fixture)


def test_noise_has_the_asked_size_and_stays_in_range():
    grey = torch.full((4, 2, 32, 32, 3), 128, dtype=torch.uint8)
    noisy = add_pixel_noise(grey, 3.0, torch.Generator().manual_seed(0))
    assert noisy.dtype == torch.uint8 and noisy.shape == grey.shape
    assert abs(float((noisy.float() - 128).std()) - 3.0) < 0.1
    assert abs(float((noisy.float() - 128).mean())) < 0.05
    black = add_pixel_noise(torch.zeros(1000, dtype=torch.uint8), 5.0)
    assert int(black.min()) == 0 and 0 < float(black.float().mean()) < 5   # clipped, not wrapped
    assert add_pixel_noise(grey, 0.0) is grey


def test_bad_noise_is_refused():
    with pytest.raises(ValueError, match='must be >= 0 grey levels'):
        add_pixel_noise(torch.zeros(3, dtype=torch.uint8), -1.0)
    with pytest.raises(ValueError, match='expects uint8'):
        add_pixel_noise(torch.zeros(3), 1.0)
    for bad in ('-0.5', 'nan', 'inf'):
        with pytest.raises(TrainConfigError, match='image_noise must be >= 0'):
            load_train_config('config/train/tiny.yaml', [f'image_noise={bad}'])


def test_the_trainer_noises_the_input_frames_but_not_the_pop_target(dataset, tmp_path):  # noqa: F811
    trainer = Trainer(config(dataset, tmp_path / 'run', 'image_noise=4'))
    size = trainer.policy_config.image_size
    seen = record_compute_loss(trainer)
    trainer.train_step()
    (batch, _), raw = seen[0], trainer.last_batch
    clean = resize(torch.from_numpy(raw['images']), size)
    assert batch['images'].shape == clean.shape
    difference = (batch['images'].float() - clean.float())
    assert 3.0 < float(difference.std()) < 5.0
    assert torch.equal(batch['pop_target'], torch.from_numpy(raw['pop_target']))
