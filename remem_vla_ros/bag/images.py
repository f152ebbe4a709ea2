# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Camera messages to the dataset's square RGB frames, and their encoding in the parquet.

Resize policy: centre-crop to a square (the model sees square views; cropping keeps geometry
undistorted), then resize to ``size`` with INTER_AREA when shrinking (no aliasing) or
INTER_LINEAR when growing. The stored encoding is data/image_codec.py's. A JPEG CompressedImage
that is already square at ``size`` (the paper's 256x256 cameras) is stored as received: no
second lossy encode, and it is decoded only at 1/8 scale (which still runs the whole entropy
decoder, so corrupt data is caught) for the statistics.
"""
from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from remem_vla_ros.data.image_codec import encode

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


# JPEG start-of-frame markers (baseline, progressive, ...), which carry the image size.
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
STATS_STRIDE = 16    # statistics sample every 16th pixel in each direction


def jpeg_size(data: bytes) -> tuple[int, int] | None:
    """(height, width) from a JPEG's start-of-frame segment, or None if not found."""
    if data[:2] != b'\xff\xd8':
        return None
    i = 2
    while i + 9 <= len(data):
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:                       # fill byte
            i += 1
            continue
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:   # markers without a length
            i += 2
            continue
        if marker in _SOF:
            return (int.from_bytes(data[i + 5:i + 7], 'big'),
                    int.from_bytes(data[i + 7:i + 9], 'big'))
        i += 2 + int.from_bytes(data[i + 2:i + 4], 'big')
    return None


def to_stored(msg: Any, msgtype: str, size: int, image_format: str, jpeg_quality: int
              ) -> tuple[bytes, np.ndarray, tuple[int, int]]:
    """A camera message -> (the bytes to store, an RGB pixel sample (M, 3) for statistics,
    the source (height, width))."""
    if msgtype == 'sensor_msgs/msg/CompressedImage' and image_format == 'jpeg':
        data = np.asarray(msg.data, dtype=np.uint8).tobytes()
        if jpeg_size(data) == (size, size):
            small = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_REDUCED_COLOR_8)
            if small is None:
                raise ImageError('CompressedImage (JPEG) does not decode: corrupt data')
            step = max(1, STATS_STRIDE // 8)
            return data, small[::step, ::step, ::-1].reshape(-1, 3), (size, size)
    bgr, jpeg = decode(msg, msgtype)
    frame = square_resize(bgr, size)
    stored = encode(frame, image_format, jpeg_quality)
    return stored, frame[::STATS_STRIDE, ::STATS_STRIDE, ::-1].reshape(-1, 3), bgr.shape[:2]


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
