# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Encoded frames in a dataset: JPEG (default) or PNG bytes, decoded to RGB uint8.

Measured here on a 256x256 camera-like frame (BENCHMARKS.md): JPEG q95 is 20 KB, 0.22 ms to
encode and 0.35 ms to decode; PNG 122 KB, 5.6 ms and 1.6 ms. Training decodes every frame of
every epoch, so JPEG q95 is the default; PNG stays available for lossless data.
"""
from __future__ import annotations

import cv2
import numpy as np


class ImageCodecError(ValueError):
    """Image bytes that do not encode or decode."""


def encode(bgr: np.ndarray, image_format: str, jpeg_quality: int = 95) -> bytes:
    """BGR uint8 (H, W, 3), as OpenCV holds images -> JPEG or PNG bytes."""
    if image_format == 'jpeg':
        ok, buf = cv2.imencode('.jpg', bgr, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
    else:
        ok, buf = cv2.imencode('.png', bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise ImageCodecError(f'{image_format} encoding failed')
    return buf.tobytes()


def decode_bytes(data: bytes) -> np.ndarray:
    """Stored image bytes (JPEG or PNG) -> RGB uint8 (H, W, 3)."""
    bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ImageCodecError('stored image bytes do not decode')
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
