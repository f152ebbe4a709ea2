# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Camera messages to the dataset's square RGB frames, and their encoding in the parquet.

Resize policy: centre-crop to a square (the model sees square views; cropping keeps geometry
undistorted), then resize to ``size`` with INTER_AREA when shrinking (no aliasing) or
INTER_LINEAR when growing. The stored encoding is data/image_codec.py's; a JPEG CompressedImage
that is already square at ``size`` is stored as received: no second lossy encode, and no cost.
"""
from __future__ import annotations

from typing import Any

import cv2
import numpy as np

RAW_ENCODINGS = ('rgb8', 'bgr8', 'mono8')
IMAGE_TYPES = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage')


class ImageError(ValueError):
    """A camera message that cannot become a frame (encoding, format, corrupt data)."""


def decode(msg: Any, msgtype: str) -> tuple[np.ndarray, bytes | None]:
    """A camera message -> (BGR uint8 (H, W, 3), the JPEG bytes when it came as JPEG).

    BGR because OpenCV decodes, resizes and encodes in BGR: staying in it saves two colour
    conversions per frame (the profile of a conversion showed them at 5 %).
    """
    if msgtype == 'sensor_msgs/msg/Image':
        if msg.encoding not in RAW_ENCODINGS:
            raise ImageError(f'image encoding {msg.encoding!r} is not supported (use one of '
                             f'{RAW_ENCODINGS}, or CompressedImage JPEG/PNG)')
        channels = 1 if msg.encoding == 'mono8' else 3
        h, w, step = msg.height, msg.width, msg.step
        data = np.asarray(msg.data, dtype=np.uint8)
        if step < w * channels or data.size < h * step:
            raise ImageError(f'image data is {data.size} bytes, {h}x{w} {msg.encoding} with '
                             f'step {step} needs {h * step}')
        rows = data[:h * step].reshape(h, step)[:, :w * channels].reshape(h, w, channels)
        if msg.encoding == 'rgb8':
            return rows[..., ::-1], None
        if msg.encoding == 'bgr8':
            return rows, None
        return np.repeat(rows, 3, axis=2), None
    data = np.asarray(msg.data, dtype=np.uint8)
    fmt = msg.format.lower()
    if 'jpeg' not in fmt and 'jpg' not in fmt and 'png' not in fmt:
        raise ImageError(f'CompressedImage format {msg.format!r} is not JPEG or PNG')
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if bgr is None:
        raise ImageError(f'CompressedImage ({msg.format}) does not decode: corrupt data')
    is_jpeg = data[:2].tobytes() == b'\xff\xd8'
    return bgr, data.tobytes() if is_jpeg else None


def square_resize(image: np.ndarray, size: int) -> np.ndarray:
    """Centre-crop to a square, then resize to (size, size); any channel order."""
    h, w = image.shape[:2]
    side = min(h, w)
    top, left = (h - side) // 2, (w - side) // 2
    square = image[top:top + side, left:left + side]
    if side == size:
        return np.ascontiguousarray(square)
    interpolation = cv2.INTER_AREA if side > size else cv2.INTER_LINEAR
    return cv2.resize(square, (size, size), interpolation=interpolation)
