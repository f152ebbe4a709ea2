# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla probe``: does the policy see where the block is, and where is it lost if not?

The spatial task's first frame differs between its three start pads only in where the block
stands; the expert's first seconds go to that pad. So does long_horizon's, with the cue light
and the three coloured blocks in view as well (the cue and the block order are the seed's or the
options', the same for every pad). For a checkpoint, this renders that frame per pad and
reports, per stage, how much the pads differ relative to the stage's norm:

    backbone rows at the action queries -> connector action features -> the action head's
    condition -> the first chunk (joint 0 at the chunk's last step, over noise draws)

next to the expert's joint 0 at the same time. A policy that sees the block has first chunks
that differ by pad the way the expert's do; one that does not samples the same mixture of pads
for every frame (within-pad spread, no between-pad difference). No memory is involved: this is
the first tick, except for the last part: the same frame held for a few ticks, how much
each memory level then differs between the pads (memory that keeps nothing stays at 0).

With ``vary='cue'`` (visual, long_horizon) the frames differ in the cue light's colour
instead, the pad held: the same stages and memory, no chunk. A frozen backbone keeps what its
pretraining frames varied in: long_horizon's own barely tells the cue colours apart (BENCHMARKS.md,
thirty-third attempt), and no policy on it can remember what it does not see.

With ``vary='order'`` (sequential) the frame is the same and the instruction differs: the six
button orders. The first press is the instruction's first colour; a backbone pretrained on the
images alone showed the orders 0.02-0.11 % apart, and no policy on it followed them (thirty-fourth
attempt; ``pretrain-backbone --text-weight`` is the remedy).

``backbone_probe`` reports the backbone rows alone for a ``remem-vla pretrain-backbone``
directory, before any policy trains on it: the rows a fresh policy's queries (seed 0) read
there, which are what its connector and memory would start from.

The first chunk is also drawn from the same frame as a dataset stores it (JPEG, quality 95, the
simulated cameras' compressed stream that bag2dataset keeps), with the same noise. Closed loop
reads raw frames; a policy that fitted the compression artefacts of its training frames gives
different chunks for the two (``codec_gap_rad``; training/augmentation.py has the remedy).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from remem_vla_ros.sim.tasks.sequential import ORDERS as SEQUENTIAL_ORDERS

PADS = ('left', 'middle', 'right')
TASKS = ('spatial', 'long_horizon')    # the tasks whose first frame shows the block on its pad
CUES = ('red', 'green', 'yellow')
CUE_TASKS = ('visual', 'long_horizon')   # ... and the cue light on
ORDER_TASKS = ('sequential',)            # the instruction names the buttons' order
# What the probe varies -> its values and the tasks whose first frame shows it.
VARIED = {'start_pad': (PADS, TASKS), 'cue': (CUES, CUE_TASKS),
          'order': (SEQUENTIAL_ORDERS, ORDER_TASKS)}
VARIED_NAME = {'start_pad': 'pad', 'cue': 'cue', 'order': 'order'}    # in the report's keys
SHOWN = {'start_pad': 'the block on its start pad', 'cue': 'the cue light',
         'order': 'the instruction'}     # what the first frame or prompt shows, for errors


def _relative(rows) -> list[float]:
    """Mean row distance of pads 1.. from pad 0, over the mean row norm ([] without rows)."""
    if rows.numel() == 0:
        return []
    scale = max(float(rows.norm(dim=-1).mean()), 1e-12)
    return [round(float((rows[0] - rows[i]).norm(dim=-1).mean()) / scale, 4)
            for i in range(1, rows.shape[0])]


def expert_joint0(seed: int, pad: str, at_s: float, task: str = 'spatial',
                  options: dict[str, Any] | None = None) -> float:
    """The expert's joint 0 at ``at_s`` into the episode, in the kinematic fast mode."""
    from remem_vla_ros.sim.evaluation import run_episode
    seen: list[float] = []

    def observer(t, state, scene) -> None:
        if not seen and t + 1e-9 >= at_s:
            seen.append(float(state.positions[0]))

    run_episode(task, seed, 'expert', {**(options or {}), 'start_pad': pad}, observer=observer)
    return seen[0]


def as_stored(rgb: np.ndarray) -> np.ndarray:
    """An RGB frame after the JPEG round trip of a recorded dataset: the quality the simulated
    cameras publish in their demos, which bag2dataset keeps."""
    import cv2

    from remem_vla_ros.data.image_codec import decode_bytes, encode
    from remem_vla_ros.sim.fast_demos import JPEG_QUALITY
    return decode_bytes(encode(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), 'jpeg', JPEG_QUALITY))


def _checked_vary(task: str, options: dict[str, Any] | None, vary: str
                  ) -> tuple[tuple[str, ...], dict[str, Any]]:
    """The values ``vary`` takes and the options; :raises ValueError: as ``probe``."""
    if vary not in VARIED:
        raise ValueError(f'the first-frame probe varies {" or ".join(VARIED)}, not {vary!r}')
    values, tasks = VARIED[vary]
    if task not in tasks:
        raise ValueError(f'the first-frame probe varying {vary} is for {", ".join(tasks)}, '
                         f'not {task!r}')
    options = dict(options or {})
    if vary in options:
        raise ValueError(f'the first-frame probe plays every {vary}; do not fix it')
    return values, options


def _first_frames(config, task: str, seed: int, options: dict[str, Any], vary: str,
                  values: tuple[str, ...]) -> tuple[np.ndarray, dict[str, Any]]:
    """The raw first frame per value (values, V, H, W, 3) and the policy's observation of it."""
    import torch

    from remem_vla_ros.model.heads import resize
    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.tasks import HOME
    from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics
    kinematics = UR5Kinematics()
    raw, instructions = [], []
    for value in values:
        scene = Scene(kinematics, task, seed, {**options, vary: value})
        frames = scene.frames()
        raw.append(np.stack([frames[c] for c in config.camera_names]))
        instructions.append(scene.episode.instruction)
    state = torch.tensor([*HOME, 0.0], dtype=torch.float32)
    return np.stack(raw), {'images': resize(torch.from_numpy(np.stack(raw)), config.image_size),
                           'instructions': instructions, 'state': state.expand(len(values), -1)}


def _backbone_stages(policy, trace) -> dict[str, list[float]]:
    import torch
    rows = trace['backbone'].split(policy.group_sizes, dim=1)   # action, hindsight, memory...
    return {'backbone_action_rows': _relative(rows[0]),
            # what the memory queries read: the rows the answer must be in to be remembered
            'backbone_memory_rows': _relative(torch.cat(rows[2:], 1))}


def backbone_probe(directory: str, seed: int = 100_000, task: str = 'spatial',
                   options: dict[str, Any] | None = None, vary: str = 'start_pad'
                   ) -> dict[str, Any]:
    """``probe``'s backbone rows for a ``pretrain-backbone`` directory, read at the queries of a
    fresh policy (seed 0) on it.

    :raises ValueError: as ``probe``, or a directory without pretrain.json.
    """
    import json
    from pathlib import Path

    from remem_vla_ros.model.backbones.base import seeded
    from remem_vla_ros.model.config import preset
    from remem_vla_ros.model.policy import ReMemVLA
    from remem_vla_ros.training.backbone_pretraining import RECIPE_FILE
    values, options = _checked_vary(task, options, vary)
    recipe = Path(directory) / RECIPE_FILE
    if not recipe.is_file():
        raise ValueError(f'{directory} has no {RECIPE_FILE}: not a remem-vla pretrain-backbone '
                         'directory (probe a policy checkpoint with --checkpoint)')
    record = json.loads(recipe.read_text())
    backbone = {f'backbone.{k}': v for k, v in record['backbone'].items()}
    config = preset('tiny').replace(**{
        **backbone, 'backbone.pretrained': str(directory),
        'memory.width': record['backbone']['width'],
        'camera_names': tuple(record['camera_names']), 'image_size': record['image_size']})
    with seeded(0):       # the queries a fresh policy starts from, whatever the caller's RNG
        policy = ReMemVLA(config).eval()
    _, first = _first_frames(config, task, seed, options, vary, values)
    trace = policy.trace(first, policy.initial_memory(len(values)))
    return {'backbone_dir': str(directory), 'task': task, 'options': options, 'seed': seed,
            'varied': vary,
            f'{VARIED_NAME[vary]}_difference_vs_{values[0]}': _backbone_stages(policy, trace)}


def probe(checkpoint: str, seed: int = 100_000, draws: int = 8, task: str = 'spatial',
          options: dict[str, Any] | None = None, vary: str = 'start_pad') -> dict[str, Any]:
    """The report for ``task`` played with ``options`` and the first frame per value of
    ``vary`` (a key of VARIED). ``vary='cue'`` (visual, long_horizon) renders the first frame
    per cue colour, the light on, and ``vary='order'`` (sequential) the same frame per
    instructed button order; both report the stages and memory alone (the first chunk is
    compared with the expert's per pad).

    :raises ValueError: a task whose first frame does not show ``vary``, or ``vary`` among the
        options.
    """
    import torch

    from remem_vla_ros.model.checkpoint import load_checkpoint
    from remem_vla_ros.model.heads import resize

    values, options = _checked_vary(task, options, vary)
    policy, info = load_checkpoint(checkpoint)
    config = policy.config
    raw, first = _first_frames(config, task, seed, options, vary, values)
    images, instructions, state = first['images'], first['instructions'], first['state'][0]
    trace = policy.trace(first, policy.initial_memory(len(values)))
    stages = {**_backbone_stages(policy, trace),
              'connector_action_features': _relative(trace['action_features']),
              'action_condition': _relative(trace['condition'])}
    memory = policy.initial_memory(len(values))
    remembered = {}
    for tick in range(1, config.memory.chunk_interval + 2):
        memory = policy.advance_memory(images, instructions, memory)
        if tick in (6, config.memory.chunk_interval + 1):
            remembered[f'after_{tick}_ticks'] = {'frame': _relative(memory.frame),
                                                 'chunk': _relative(memory.chunk)}
    if vary != 'start_pad':     # the first chunk is compared with the expert's per pad only
        return {'checkpoint': str(checkpoint), 'task': task, 'options': options, 'seed': seed,
                'backbone': config.backbone.identity, 'varied': vary,
                f'{VARIED_NAME[vary]}_difference_vs_{values[0]}': stages,   # the others
                f'memory_difference_vs_{values[0]}': remembered}
    # The same frames as a dataset stores them, for the first chunk's codec gap below.
    stored = resize(torch.from_numpy(np.stack([[as_stored(view) for view in views]
                                               for views in raw])), config.image_size)
    end = config.action_head.chunk_size - 1
    at_s = end / info.fps

    def first_joint0(views: torch.Tensor, i: int) -> np.ndarray:
        observation = {'images': views[i:i + 1].expand(draws, -1, -1, -1, -1),
                       'instructions': [instructions[i]] * draws,
                       'state': state.expand(draws, -1)}
        generator = torch.Generator().manual_seed(0)
        chunk, _, _ = policy.sample_actions(observation, policy.initial_memory(draws),
                                            generator=generator)
        return chunk[:, end, 0].numpy()

    chunks = {}
    for i, pad in enumerate(PADS):
        joint0 = first_joint0(images, i)
        chunks[pad] = {'policy_mean': round(float(joint0.mean()), 3),
                       'policy_spread': round(float(joint0.std()), 3),
                       'policy_mean_stored_frame': round(float(first_joint0(stored, i).mean()),
                                                         3),
                       'expert': round(expert_joint0(seed, pad, at_s, task, options), 3)}
    means = np.array([chunks[p]['policy_mean'] for p in PADS])
    codec_gap = max(abs(chunks[p]['policy_mean'] - chunks[p]['policy_mean_stored_frame'])
                    for p in PADS)
    expert = np.array([chunks[p]['expert'] for p in PADS])
    return {
        'checkpoint': str(checkpoint), 'task': task, 'options': options, 'seed': seed,
        'draws': draws,
        'backbone': config.backbone.identity,
        'varied': vary,
        f'{VARIED_NAME[vary]}_difference_vs_{values[0]}': stages,     # middle, right
        'joint0_at_chunk_end': {'time_s': round(at_s, 2), **chunks},
        'memory_difference_vs_left': remembered,
        # 1 = the policy's first chunks separate the pads as widely as the expert's.
        'between_pad_range_ratio': round(float(np.ptp(means) / max(np.ptp(expert), 1e-6)), 3),
        # How far (rad, joint 0, worst pad) the raw frame's first chunk ends from the stored
        # frame's: 0 for a policy that reads only what both show.
        'codec_gap_rad': round(float(codec_gap), 3),
    }
