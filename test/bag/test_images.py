# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Camera messages to stored frames: pass-through of ready JPEGs, resize policy, rejections."""
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.images import ImageError, jpeg_size, square_resize, to_stored
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.bag.synthetic import TYPESTORE, Recording, write_recording
from remem_vla_ros.data.dataset import LeRobotDataset


def jpeg(h, w, value=128):
    ok, buf = cv2.imencode('.jpg', np.full((h, w, 3), value, np.uint8))
    return buf.tobytes()


def compressed(data):
    return SimpleNamespace(format='jpeg', data=np.frombuffer(data, np.uint8))


def test_jpeg_size_reads_the_start_of_frame():
    assert jpeg_size(jpeg(48, 64)) == (48, 64)
    assert jpeg_size(b'\x89PNG....') is None


def test_a_ready_jpeg_is_stored_unchanged_and_a_corrupt_one_is_refused():
    data = jpeg(64, 64, value=200)
    stored, sample, shape = to_stored(compressed(data), 'sensor_msgs/msg/CompressedImage', 64,
                                      'jpeg', 95)
    assert stored == data and shape == (64, 64) and abs(sample.mean() - 200) < 3
    broken = data[:30] + bytes(len(data) - 30)
    with pytest.raises(ImageError, match='does not decode'):
        to_stored(compressed(broken), 'sensor_msgs/msg/CompressedImage', 64, 'jpeg', 95)
    other, _, shape = to_stored(compressed(jpeg(48, 64)), 'sensor_msgs/msg/CompressedImage',
                                32, 'jpeg', 95)
    assert shape == (48, 64) and jpeg_size(other) == (32, 32)


def test_square_resize_centre_crops():
    image = np.zeros((40, 60, 3), np.uint8)
    image[:, 10:50] = 255                     # the centred 40x40 square is white
    out = square_resize(image, 20)
    assert out.shape == (20, 20, 3) and out.min() == 255


def test_pass_through_end_to_end(tmp_path):
    rec = Recording(duration_s=1.5, width=64, height=64, compressed=True)
    bag = write_recording(tmp_path / 'bag', rec)
    convert([bag], tmp_path / 'ds', load_profile(overrides={'image_size': 64}), progress=False)
    with Reader(bag) as reader:
        sources = {TYPESTORE.deserialize_cdr(raw, c.msgtype).data.tobytes()
                   for c, _, raw in reader.messages() if c.topic.endswith('image_raw')}
    ds = LeRobotDataset(tmp_path / 'ds')
    stored = [f.images['wrist'] for f in ds.frames(0, decode=False)]
    assert stored and all(s in sources for s in stored)
