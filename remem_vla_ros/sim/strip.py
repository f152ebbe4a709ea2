# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""An episode as one image: camera frames side by side, each labelled with its time."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def write_strip(path: Path, frames: list[tuple[float, np.ndarray]], title: str,
                columns: int = 10) -> None:
    """Up to ``columns`` RGB frames, evenly spread over the episode, in one PNG at ``path``."""
    if not frames:
        return
    picks = np.linspace(0, len(frames) - 1, min(columns, len(frames))).round().astype(int)
    tiles = []
    for i in picks:
        t, rgb = frames[i]
        tile = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
        cv2.putText(tile, f'{t:.0f} s', (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255),
                    1, cv2.LINE_AA)
        tiles.append(tile)
    strip = np.concatenate(tiles, axis=1)
    banner = np.zeros((24, strip.shape[1], 3), np.uint8)
    cv2.putText(banner, title, (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                cv2.LINE_AA)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.concatenate([banner, strip], axis=0))
