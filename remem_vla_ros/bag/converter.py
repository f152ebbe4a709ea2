# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""bag2dataset: bags -> one LeRobot v3.0 dataset, in parallel, atomically.

Each bag is converted in a worker process into part files in a staging directory beside the
output (episode.py); the parent then places the parts into the dataset's data files in bag order
(so the result does not depend on which worker finished first) and writes the meta files. Only
when everything is written does the staging directory take the output's name (one rename); a
failed or interrupted run leaves at most a ``.partial-*`` directory, never something that looks
like a dataset. Appending builds the new dataset beside the old one from hard links of its
files and swaps the two the same way.
"""
from __future__ import annotations

import logging
import os
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from remem_vla_ros.bag.episode import EpisodePart, EpisodeReport, convert_bag
from remem_vla_ros.bag.profile import BagProfile
from remem_vla_ros.bag.reading import BagError, bag_sha256, find_bags
from remem_vla_ros.data.lerobot import DatasetError, DatasetWriter, make_features

log = logging.getLogger(__name__)


@dataclass
class Summary:
    out: Path
    episodes: int = 0
    frames: int = 0
    reports: list[EpisodeReport] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)   # (bag, error)

    def lines(self) -> list[str]:
        out = [f'{self.out}: {self.episodes} episodes, {self.frames} frames']
        for r in self.reports:
            rates = ', '.join(f'{t} {hz:g} Hz' for t, hz in r.rates_hz.items())
            state = (f'dropped: {r.dropped}' if r.dropped else f'{r.frames} frames')
            extra = f'; stale {r.stale} s, kept grid {r.cut}' if r.stale else ''
            out.append(f'  {r.bag} [episode {r.episode}]: {state}{extra}'
                       + (f' ({rates})' if rates else ''))
        for bag, error in self.failures:
            out.append(f'  FAILED {bag}: {error}')
        return out


def _convert_one(path: str, profile: BagProfile, features: dict, work_dir: str,
                 instruction: str | None) -> tuple[list[EpisodePart], list[EpisodeReport]]:
    sha = bag_sha256(Path(path))
    return convert_bag(Path(path), profile, features, Path(work_dir), instruction, sha)


def features_for(profile: BagProfile) -> dict[str, dict[str, Any]]:
    return make_features(profile.camera_names, profile.image_size, profile.state_names,
                         profile.state_names)


def convert(inputs: list[str | Path], out: str | Path, profile: BagProfile,
            instruction: str | None = None, keep_going: bool = False, workers: int = 1,
            append: bool = False, progress: bool = True) -> Summary:
    """Convert bags into a dataset at ``out``.

    :raises BagError: a bag fails and ``keep_going`` is off, or every bag fails.
    :raises DatasetError: ``out`` exists (and ``append`` is off) or cannot be written.
    """
    from tqdm import tqdm

    out = Path(out)
    bags = find_bags(inputs)
    if not bags:
        raise BagError(f'no bags found in {[str(p) for p in inputs]}')
    if out.exists() and not append:
        raise DatasetError(f'{out} already exists: choose a new --out, or --append to add '
                           f'episodes to it')
    if append and not (out / 'meta' / 'info.json').is_file():
        raise DatasetError(f'--append: {out} is not a dataset (no meta/info.json)')
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f'{out.name}.partial-', dir=parent))
    except OSError as error:
        raise DatasetError(f'cannot write beside {out}: {error.strerror}') from None
    summary = Summary(out=out)
    try:
        features = features_for(profile)
        work = staging / '.parts'
        work.mkdir()
        results: dict[Path, tuple[list[EpisodePart], list[EpisodeReport]]] = {}
        bar = tqdm(total=len(bags), unit='bag', desc='bag2dataset', disable=not progress)
        with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
            futures = {pool.submit(_convert_one, str(b), profile, features, str(work),
                                   instruction): b for b in bags}
            for future in as_completed(futures):
                bag = futures[future]
                try:
                    results[bag] = future.result()
                except BagError as error:
                    if not keep_going:
                        for f in futures:
                            f.cancel()
                        raise
                    summary.failures.append((str(bag), str(error)))
                bar.update(1)
                bar.set_postfix(frames=sum(p.record.length for r in results.values()
                                           for p in r[0]))
        bar.close()
        metadata = {'joint_names': list(profile.joint_names),
                    'camera_names': list(profile.camera_names), 'fps': profile.fps,
                    'robot_type': profile.robot_type, 'state_names': list(profile.state_names),
                    'gripper': {'joint': profile.gripper.joint,
                                'command_topic': profile.gripper.command_topic,
                                'meaning': '0 open, 1 closed'},
                    'action': 'state at t + 1 (absolute joint positions, binary gripper)',
                    'image_format': profile.image_format, 'time_source': profile.time_source}
        if append:
            writer = DatasetWriter.extend(staging, out, features, profile.fps,
                                          profile.robot_type, metadata)
        else:
            writer = DatasetWriter(staging, features, profile.fps, profile.robot_type, metadata)
        for bag in bags:           # bag order, not completion order: reproducible output
            if bag not in results:
                continue
            parts, reports = results[bag]
            summary.reports.extend(reports)
            for part in parts:
                writer.add_episode(part.path, part.record)
                part.path.unlink()
                summary.episodes += 1
                summary.frames += part.record.length
        if summary.episodes == 0:
            raise BagError('no episode could be converted:\n' + '\n'.join(summary.lines()[1:]))
        writer.finish()
        shutil.rmtree(work)
        _publish(staging, out, append)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return summary


def _publish(staging: Path, out: Path, append: bool) -> None:
    """Give the finished staging directory the output's name."""
    if not append:
        try:
            os.rename(staging, out)
        except OSError as error:
            raise DatasetError(f'cannot create {out}: {error.strerror}') from None
        return
    old = out.with_name(f'{out.name}.old-{os.getpid()}')
    os.rename(out, old)
    os.rename(staging, out)
    shutil.rmtree(old)
