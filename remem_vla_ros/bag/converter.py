# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""bag2dataset: bags -> one LeRobot v3.0 dataset, in parallel, atomically.

Two parallel phases over worker processes (episode.py): index every bag (pass 1, small
results), then, after the parent has given each kept episode its place in bag order (so the
result does not depend on which worker finished first), write every bag's frames straight into
their episodes' data files (pass 2). The dataset is built in a staging directory beside the
output; only when everything is written does it take the output's name (one rename), so a
failed or interrupted run leaves nothing that looks like a dataset. Appending builds the new
dataset beside the old one from hard links of its files and swaps the two the same way.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from remem_vla_ros.bag.episode import EpisodeReport, index_bag, write_frames
from remem_vla_ros.bag.profile import BagProfile
from remem_vla_ros.bag.reading import BagError, find_bags
from remem_vla_ros.data.lerobot import DatasetError, DatasetWriter, make_features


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
            state = (f'dropped: {r.dropped}' if r.dropped else f'{r.frames} frames' + (
                f', {r.policy_frames} of them driven by the policy (no action loss)'
                if r.policy_frames else ''))
            extra = f'; stale {r.stale} s, kept grid {r.cut}' if r.stale else ''
            out.append(f'  {r.bag} [episode {r.episode}]: {state}{extra}'
                       + (f' ({rates})' if rates else ''))
        for bag, error in self.failures:
            out.append(f'  FAILED {bag}: {error}')
        return out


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
        bar = tqdm(total=2 * len(bags), unit='pass', desc='bag2dataset', disable=not progress)
        with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
            plans = _run(pool, bar, summary, keep_going,
                         {pool.submit(index_bag, b, profile, instruction): b for b in bags})
            placements = {}
            for bag in bags:           # bag order, not completion order: reproducible output
                if bag in plans:
                    summary.reports.extend(plans[bag].reports)
                    placements[bag] = [writer.place(e['state'].shape[0], plans[bag].task)
                                       for e in plans[bag].kept]
            bar.total = len(bags) + len(plans)
            records = _run(pool, bar, summary, keep_going, {
                pool.submit(write_frames, plans[b], profile, features, staging, placements[b]):
                b for b in plans if placements[b]})
        bar.close()
        for bag in set(placements) - set(records):    # failed while writing: no orphans
            for placement in placements[bag]:
                placement.path(staging).unlink(missing_ok=True)
        written = [(p, r) for bag in records for p, r in zip(placements[bag], records[bag])]
        summary.episodes = len(written)
        summary.frames = sum(r.length for _, r in written)
        if not written:
            raise BagError('no episode could be converted:\n'
                           + '\n'.join(summary.lines()[1:]))
        writer.finish(written)
        _publish(staging, out, append)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return summary


def _run(pool, bar, summary: Summary, keep_going: bool, futures: dict) -> dict[Path, Any]:
    """Results of one parallel phase by bag; a failing bag stops everything unless
    ``keep_going``, where it is listed in the summary instead."""
    results = {}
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
    return results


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
