# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Pixel noise on the frames the policy trains on (``image_noise`` in the training config).

Why: a dataset stores frames as JPEG (data/image_codec.py), while a deployed policy reads the
camera's raw frames. Where the demos repeat a scene exactly (a simulator, or a fixed start
pose), the same compressed frame is seen hundreds of times, and the policy can fit its
compression artefacts: the committed spatial checkpoint sent the arm to the middle pad from the
dataset's first frame, and 30 % of the way to the right pad from the same frame rendered raw
(mean pixel difference 0.4 of 255; BENCHMARKS.md, "tenth attempt"). Gaussian noise a few grey
levels wide, drawn afresh for each walked frame, makes every presentation of such a frame
different, so the policy is pushed to read what is visible in any frame a camera could give
(with ``replay_frames`` a frame drawn from the ring keeps the noise it was walked with, the
frame its stored memory step saw). It is applied at the
size the backbone reads (after the area resize, which would otherwise average it away), to the
policy's input only: the past frame that Past Observation Prediction reconstructs stays clean.

Measured so far, it narrows the gap and does not close it: with 3 grey levels (and replayed
streaming) the probe's raw-against-stored difference fell from 0.098 to 0.061 rad. The noise is
zero-mean, so the codec's structured artefacts still stand out of the average of many draws.
"""
from __future__ import annotations

import torch


def add_pixel_noise(images: torch.Tensor, std: float,
                    generator: torch.Generator | None = None) -> torch.Tensor:
    """uint8 images (any shape) plus N(0, std^2) grey levels, rounded and clipped to 0..255.

    :param std: the noise's standard deviation in grey levels (0: the images unchanged).
    """
    if std < 0:
        raise ValueError(f'image noise std must be >= 0 grey levels, got {std}')
    if images.dtype != torch.uint8:
        raise ValueError(f'pixel noise expects uint8 images, got {images.dtype}')
    if std == 0:
        return images
    noise = torch.randn(images.shape, generator=generator, device=images.device) * std
    return (images.float() + noise).round().clamp(0, 255).to(torch.uint8)
