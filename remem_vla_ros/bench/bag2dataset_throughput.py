# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""bag2dataset throughput against the raw read + decode bound, worker scaling, and peak RSS.

All on synthetic bags written first (bag/synthetic.py: two cameras at 30 Hz, joint states at
125 Hz), in a spawned process so this one stays small. The bound is one pass over the same bags
that deserialises every joint state and decodes every third camera message (the ones a 10 Hz
grid uses), with no sync, resize, encode or write: what any converter must at least do. The
ratio bound / conversion over the same bags with one worker is the number to compare across
machines; a single bag's time also carries the fixed cost of starting a worker and writing the
meta files. Peak RSS of a conversion is measured in a fresh process for a bag and for one 4x
longer: the same figure means memory does not grow with the recording. (The fresh process is
forked from this small one: a child's ru_maxrss counts what it inherited before exec.)
"""
from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from remem_vla_ros.bag.images import decode
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.bag.reading import Bag
from remem_vla_ros.bag.synthetic import Recording, write_recording


def raw_bound_s(path: Path, profile) -> tuple[float, int]:
    """Seconds for read + joint-state deserialisation + decoding every third image."""
    start = time.perf_counter()
    decoded = 0
    with Bag(path) as bag:
        ordinal: dict[str, int] = {}
        cams = {c.topic for c in profile.cameras.values()}
        for topic, _, raw in bag.messages(list(bag.topics)):
            msgtype = bag.topics[topic]
            if topic in cams:
                ordinal[topic] = ordinal.get(topic, -1) + 1
                if ordinal[topic] % 3 == 0:
                    decode(bag.deserialize(raw, msgtype, topic), msgtype)
                    decoded += 1
            elif topic == profile.joint_states_topic:
                bag.deserialize(raw, msgtype, topic)
    return time.perf_counter() - start, decoded


def codec_choice(repeats: int = 50) -> dict[str, dict[str, float]]:
    """Size and speed of the stored encodings on a 256x256 camera-like frame (smooth scene +
    sensor noise, which is what makes real frames hard to compress)."""
    import cv2
    import numpy as np

    from remem_vla_ros.data.image_codec import decode_bytes, encode

    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:256, 0:256]
    scene = np.stack([128 + 60 * np.sin(x / 20), 128 + 60 * np.cos(y / 25),
                      100 + 50 * np.sin((x + y) / 30)], -1)
    bgr = np.clip(scene + rng.normal(0, 4, scene.shape), 0, 255).astype(np.uint8)
    out = {}
    for name in ('jpeg', 'png'):
        start = time.perf_counter()
        for _ in range(repeats):
            data = encode(bgr, name, 95)
        encode_ms = (time.perf_counter() - start) / repeats * 1e3
        start = time.perf_counter()
        for _ in range(repeats):
            rgb = decode_bytes(data)
        decode_ms = (time.perf_counter() - start) / repeats * 1e3
        error = np.abs(rgb.astype(int) - cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)).mean()
        out[name] = {'kb': round(len(data) / 1024, 1), 'encode_ms': round(encode_ms, 3),
                     'decode_ms': round(decode_ms, 3), 'mean_abs_error': round(float(error), 2)}
    return out


def _convert_in_process(bags: list[Path], out: Path, workers: int) -> tuple[float, int]:
    from remem_vla_ros.bag.converter import convert
    start = time.perf_counter()
    summary = convert(bags, out, load_profile(), workers=workers, progress=False)
    return time.perf_counter() - start, summary.frames


def _peak_rss_mb(bag: Path, out: Path) -> float:
    """Peak RSS of a conversion (one worker) in a fresh process, MB."""
    code = ('import resource, sys; from remem_vla_ros.bag.converter import convert; '
            'from remem_vla_ros.bag.profile import load_profile; '
            f'convert([{str(bag)!r}], {str(out)!r}, load_profile(), workers=1, progress=False); '
            'print(max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, '
            'resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss))')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            check=True)
    return round(int(result.stdout.split()[-1]) / 1024, 1)


def run(duration_s: float = 20.0, width: int = 640, height: int = 480, compressed: bool = True,
        bags: int = 4, workers: int = 2) -> int:
    work = Path(tempfile.mkdtemp(prefix='bag2dataset-bench-'))
    try:
        rec = Recording(duration_s=duration_s, width=width, height=height,
                        compressed=compressed, jitter_s=0.002)
        specs = [(work / f'bag{i}', Recording(**{**rec.__dict__, 'seed': i}))
                 for i in range(bags)]
        specs.append((work / 'long', Recording(**{**rec.__dict__,
                                                  'duration_s': 4 * duration_s})))
        with ProcessPoolExecutor(max_workers=workers,
                                 mp_context=multiprocessing.get_context('spawn')) as pool:
            written = list(pool.map(write_recording, *zip(*specs)))
        paths, long_bag = written[:-1], written[-1]
        profile = load_profile()
        bound = [raw_bound_s(p, profile) for p in paths]
        bound_s = sum(b[0] for b in bound)
        one_s, frames = _convert_in_process(paths[:1], work / 'one', workers=1)
        serial_s, all_frames = _convert_in_process(paths, work / 'serial', workers=1)
        parallel_s, _ = _convert_in_process(paths, work / 'parallel', workers=workers)
        rss_1x = _peak_rss_mb(paths[0], work / 'rss1')
        rss_4x = _peak_rss_mb(long_bag, work / 'rss4')
        bag_mb = sum(f.stat().st_size for f in paths[0].rglob('*') if f.is_file()) / 1e6
        source = f'{width}x{height} ' + ('JPEG CompressedImage' if compressed else 'rgb8 Image')
        result = {
            'benchmark': 'bag2dataset',
            'bag': {'duration_s': duration_s, 'cameras': 2, 'camera_hz': rec.camera_hz,
                    'source': source, 'joint_states_hz': rec.joint_states_hz,
                    'size_mb': round(bag_mb, 1)},
            'output': '256x256 JPEG q95, 10 Hz grid',
            'bags': bags,
            'frames_per_bag': frames,
            'raw_bound_frames_per_s': round(all_frames / bound_s, 1),
            'convert_frames_per_s_1_worker': round(all_frames / serial_s, 1),
            'ratio_to_raw_bound': round(bound_s / serial_s, 3),
            'convert_s_one_bag': round(one_s, 3),
            f'convert_frames_per_s_{workers}_workers': round(all_frames / parallel_s, 1),
            'speedup': round(serial_s / parallel_s, 2),
            'workers': workers,
            'peak_rss_mb_1x': rss_1x,
            'peak_rss_mb_4x': rss_4x,
            'cpu_count': os.cpu_count(),
            'codec_256x256': codec_choice(),
        }
        print(json.dumps(result, indent=2))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(run())
