# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Self-supervised pretraining of the tiny backbone on a dataset's frames, before it is frozen.

Why: ReMem-VLA's backbone is a pretrained VLM whose outputs at the query positions describe the
images. The tiny backbone's seeded random init does not: its query outputs change by about 0.4 %
between frames of different episodes (text changes them by 50 %), so the action head is blind and
the memory queries converge to an input-independent fixed point. This module gives the tiny
backbone what pretraining gives a real VLM, with no action labels, and then it is frozen for
policy training like the 2B one (the issue's "a backbone pretrained on the simulated images with
a self-supervised objective and then frozen").

Objective, per sample::

    [instruction | view patches | R readout tokens]  ->  backbone  ->  R outputs (B, R, D)
    image:  each readout output alone decodes both views at low resolution, minus the dataset's
            mean frame (so the arm, the block and the lights carry the loss, not the table)
    carry:  each readout output also decodes its own input vector (linear)
    text:   the first ``decoded_readouts`` outputs, where the policy's action queries sit, each
            decode the instruction's bytes (linear, cross-entropy over 256 byte values)

The readout inputs are a learnable vector per position plus a random vector of random norm up to
the final norm's scale, sqrt(D): that is what the memory feeds back, so the backbone learns to
write the image into any trailing token whatever it carries, and to keep what it carried (a
language model's residual stream keeps a token's identity in the same way). The decoders and
readout vectors are thrown away; only the backbone's weights are written.

With ``carry_steps`` N > 1 each sample takes N passes, as N memory writes follow each other in
an episode: every later pass sees fresh frames and is fed what the memory update would feed,
b x the last pass's output + (1 - b) x what that pass was fed (b = ``carry_beta``), and every
pass's output must still decode the vector the first was fed. One pass only asks a write to
keep what it was fed, in coordinates of its own; the decoder shared over N passes asks the
writes to keep it in the same ones, as a chain of writes over a long wait needs. Measured on
long_horizon, 2 passes kept the cue no longer than 1 (BENCHMARKS.md, fiftieth attempt).

The carried vectors are faded in over the first third of the steps (``carry_ramp``): fed at
full scale from step 0, they made the readouts' attention random before it had learnt where to
look, and most runs stayed at the mean frame (BENCHMARKS.md, thirty-fourth attempt).

The text objective is what a VLM's language pretraining gives its outputs: they depend on what
the instruction says. Without it nothing asks the readouts to read the instruction, and on
sequential (press three buttons in the instructed order) the six orders' rows differed by
0.02-0.11 %, so no policy could follow them (``text_weight`` 0); with it, by 50-103 % at the
action rows (BENCHMARKS.md, thirty-fourth attempt).

Some seeds never leave the trivial solution, decoding the mean frame (the normalised image loss
stays near 1.0 while the carry loss falls), and the frozen backbone is then blind: on the spatial
frames at 128 wide seed 0 did so (a lower lr too) and seed 1 did not. Such a seed is given up at
``plateau_step`` for the next one; pretrain.json names the seeds given up.

Output directory: ``backbone.safetensors`` (what ``backbone.pretrained`` loads) and
``pretrain.json`` (backbone config, recipe, dataset, losses, the image sensitivity before and
after, the time it took).
"""
from __future__ import annotations

import json
import logging
import math
import platform
import time
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.data.image_codec import decode_bytes
from remem_vla_ros.model.backbones.tiny import PRETRAINED_WEIGHTS, TinyBackbone
from remem_vla_ros.model.config import BackboneConfig, PolicyConfig
from remem_vla_ros.model.heads import resize
from remem_vla_ros.training.pretrain_config import PretrainConfig, PretrainError

RECIPE_FILE = 'pretrain.json'

log = logging.getLogger(__name__)


@dataclass
class FrameBank:
    """Frames held in memory at the policy's input size."""

    images: torch.Tensor        # (N, V, S, S, 3) uint8
    instructions: list[str]     # (N,)
    episodes: np.ndarray        # (N,) the episode each frame came from
    indices: np.ndarray         # (N,) its index in that episode

    def __len__(self) -> int:
        return self.images.shape[0]


def _evenly(count: int, lengths: list[int]) -> list[Counter]:
    """Per episode, how often each of its frames is among ``count`` frames at evenly spaced
    indices of the episodes' ``lengths`` laid end to end."""
    total = sum(lengths)
    stride = max(1, total // max(count, 1))
    picks, index = [], 0
    for length in lengths:
        picks.append(Counter(range((-index) % stride, length, stride)))
        index += length
    return picks


def load_frames(dataset: LeRobotDataset, cameras: tuple[str, ...], image_size: int,
                count: int, progress: bool = False, opening_frames: int = 0,
                opening_share: float = 0.0) -> FrameBank:
    """``count`` frames at evenly spaced indices of the whole dataset (every episode gets its
    share, start to end), decoded and resized to ``image_size``; with ``opening_share`` > 0
    that share of them evenly spaced over every episode's first ``opening_frames`` frames
    instead (a frame drawn by both is in the bank twice)."""
    missing = [c for c in cameras if c not in dataset.camera_names]
    if missing:
        raise PretrainError(f'{dataset.root} has cameras {dataset.camera_names}; the policy '
                            f'config needs {list(cameras)} (missing {missing})')
    if dataset.num_frames == 0:
        raise PretrainError(f'{dataset.root} has no frames')
    lengths = [dataset.episode_length(e) for e in range(dataset.num_episodes)]
    opening = round(count * opening_share) if opening_frames else 0
    wanted = _evenly(count - opening, lengths)
    if opening:
        for picks, extra in zip(wanted, _evenly(opening, [min(opening_frames, n)
                                                          for n in lengths])):
            picks.update(extra)
    images, instructions, episodes, indices = [], [], [], []
    bar = _bar(dataset.num_episodes, 'episode', progress)
    for e in range(dataset.num_episodes):
        for i, frame in enumerate(dataset.frames(e, decode=False)):
            if wanted[e][i]:
                views = resize(torch.from_numpy(np.stack([decode_bytes(frame.images[c])
                                                          for c in cameras])), image_size)
                images.extend([views] * wanted[e][i])
                instructions.extend([frame.task] * wanted[e][i])
                episodes.extend([e] * wanted[e][i])
                indices.extend([i] * wanted[e][i])
        bar.update(1)
    bar.close()
    return FrameBank(torch.stack(images), instructions, np.asarray(episodes),
                     np.asarray(indices))


def image_sensitivity(backbone: TinyBackbone, bank: FrameBank, queries: torch.Tensor,
                      samples: int = 64) -> float:
    """How much the outputs at the query positions change with the frame, the instruction held
    fixed: the spread over frames of each output row, over its mean norm (0 = blind)."""
    g = torch.Generator().manual_seed(0)
    pick = torch.randperm(len(bank), generator=g)[:samples]
    images = bank.images[pick]
    q = queries.expand(images.shape[0], -1, -1)
    with torch.no_grad():
        out = backbone.full_pass(images, [bank.instructions[int(pick[0])]] * images.shape[0], q)
    return float(out.std(0).norm(dim=-1).mean() / out.norm(dim=-1).mean())


class _Objective(nn.Module):
    """Readout vectors and the decoders: trained with the backbone, then thrown away."""

    def __init__(self, width: int, views: int, config: PretrainConfig,
                 instruction_bytes: int) -> None:
        super().__init__()
        self.readouts = nn.Parameter(torch.randn(config.readouts, width) * 0.02)
        pixels = views * config.target_size ** 2 * 3
        self.image = nn.Sequential(nn.Linear(width, 256), nn.GELU(), nn.Linear(256, pixels))
        self.carry = nn.Linear(width, width)
        if config.text_weight > 0:      # made only then: the init draws stay those of before
            self.text = nn.Linear(width, instruction_bytes * 256)


def _bar(total: int, unit: str, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, unit=unit, disable=not enabled, dynamic_ncols=True)


def carry_scale(step: int, config: PretrainConfig) -> float:
    """The carried vectors' scale at ``step``: from 0 up to 1 over the first ``carry_ramp``
    share of the steps (the attention learns where to look before its queries carry noise)."""
    ramp = config.carry_ramp * config.steps
    return min(1.0, step / ramp) if ramp > 0 else 1.0


def text_loss(objective: _Objective, rows: torch.Tensor, ids: torch.Tensor,
              mask: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of each of ``rows`` (B, r, D) decoding the instruction bytes ``ids``
    (B, L), averaged over the bytes ``mask`` (B, L) marks (the left padding is not scored)."""
    B, r, _ = rows.shape
    logits = objective.text(rows).view(B, r, ids.shape[1], 256)
    per_byte = F.cross_entropy(logits.flatten(0, 2), ids[:, None].expand(-1, r, -1).flatten(),
                               reduction='none').view(B, r, -1)
    weight = mask[:, None].expand_as(per_byte).float()
    return (per_byte * weight).sum() / weight.sum().clamp(min=1.0)


def _targets(images: torch.Tensor, size: int, mean: torch.Tensor) -> torch.Tensor:
    """(B, V, S, S, 3) uint8 -> (B, V * size * size * 3) in [-1, 1], minus the mean frame."""
    small = resize(images, size).float() / 127.5 - 1.0
    return (small - mean).flatten(1)


def plateau_image_loss(losses: list[dict[str, float]], config: PretrainConfig) -> float:
    """Mean image loss over the logged steps in (plateau_step / 2, plateau_step]: about 1.0 where
    the decoders only learnt the mean frame (the loss is normalised by the targets' variance)."""
    window = [row['image'] for row in losses
              if config.plateau_step / 2 < row['step'] <= config.plateau_step]
    return sum(window) / len(window)


@dataclass
class _Attempt:
    backbone: TinyBackbone
    probe: torch.Tensor             # the query inputs image_sensitivity reads the outputs at
    before: float                   # image sensitivity of the seeded init
    losses: list[dict[str, float]]
    plateau: float | None           # the plateau window's image loss where it stopped there


def _attempt(bank: FrameBank, mean: torch.Tensor, seeded: BackboneConfig, views: int,
             image_size: int, config: PretrainConfig, progress: bool) -> _Attempt:
    """One pretraining run from ``config.seed``, ``mean`` the bank's mean frame at the target
    size; it stops at plateau_step when stuck."""
    torch.manual_seed(config.seed)
    backbone = TinyBackbone(seeded, views, image_size)
    D = backbone.width
    objective = _Objective(D, views, config, seeded.max_instruction_bytes)
    probe = torch.randn(1, config.readouts, D) * 0.02
    before = image_sensitivity(backbone, bank, probe)
    backbone.requires_grad_(True)
    params = [*backbone.parameters(), *objective.parameters()]
    optimizer = torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)
    target_var = float(_targets(bank.images[:512], config.target_size, mean).var())
    check_plateau = config.steps > config.plateau_step
    losses: list[dict[str, float]] = []
    bar = _bar(config.steps, 'step', progress)
    g = torch.Generator().manual_seed(config.seed)
    for step in range(config.steps):
        lr = config.lr * 0.5 * (1 + math.cos(math.pi * step / config.steps))
        for group in optimizer.param_groups:
            group['lr'] = lr
        pick = torch.randint(len(bank), (config.batch_size,), generator=g)
        images = bank.images[pick]
        B, R = config.batch_size, config.readouts
        # What memory feeds back: any direction, any norm up to the final norm's sqrt(D).
        carried = (torch.randn(B, R, D, generator=g) * torch.rand(B, R, 1, generator=g)
                   * carry_scale(step, config))
        instructions = [bank.instructions[int(i)] for i in pick]
        fed = objective.readouts + carried
        image_loss = carry_loss = 0.0
        for carry_pass in range(config.carry_steps):
            if carry_pass:      # a later write: a fresh frame, fed the EMA memory would feed
                pick = torch.randint(len(bank), (B,), generator=g)
                images = bank.images[pick]
                instructions = [bank.instructions[int(i)] for i in pick]
                fed = config.carry_beta * out_rows + (1 - config.carry_beta) * fed
            out_rows = backbone.trainable_pass(images, instructions, fed)
            if carry_pass == 0:
                first_rows, first_instructions = out_rows, instructions
            rows = torch.stack([torch.randperm(R, generator=g)[:config.decoded_readouts]
                                for _ in range(B)])                           # (B, r)
            decoded = objective.image(out_rows.gather(1, rows[..., None].expand(-1, -1, D)))
            target = _targets(images, config.target_size, mean)[:, None].expand_as(decoded)
            image_loss = image_loss + F.mse_loss(decoded, target) / target_var
            # Every pass decodes what the first was fed.  E[rand^2] = 1/3.
            carry_loss = carry_loss + F.mse_loss(objective.carry(out_rows), carried) * 3.0
        image_loss, carry_loss = image_loss / config.carry_steps, carry_loss / config.carry_steps
        loss = image_loss + config.carry_weight * carry_loss
        if config.text_weight > 0:
            ids, mask = backbone.tokenize(first_instructions, images.device)
            text = text_loss(objective, first_rows[:, :config.decoded_readouts], ids, mask)
            loss = loss + config.text_weight * text
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 1.0)
        optimizer.step()
        if step % 50 == 0 or step == config.steps - 1 or step == config.plateau_step:
            losses.append({'step': step, 'image': image_loss.item(), 'carry': carry_loss.item(),
                           **({'text': text.item()} if config.text_weight > 0 else {})})
            bar.set_postfix(image=round(losses[-1]['image'], 3),
                            carry=round(losses[-1]['carry'], 3))
        bar.update(1)
        if check_plateau and step == config.plateau_step:
            plateau = plateau_image_loss(losses, config)
            if plateau >= config.plateau_loss:
                bar.close()
                return _Attempt(backbone, probe, before, losses, plateau)
    bar.close()
    return _Attempt(backbone, probe, before, losses, None)


def pretrain(dataset_dir: str | Path, out: str | Path, policy_config: PolicyConfig,
             config: PretrainConfig = PretrainConfig(), progress: bool = False
             ) -> dict[str, Any]:
    """Pretrain ``policy_config``'s tiny backbone on the dataset's frames; write ``out``.

    A seed whose image loss stays at the mean frame is given up at plateau_step for the next
    one (``config.restarts`` times); :raise PretrainError: when every seed stays there, and
    nothing is written.
    :return: what pretrain.json records.
    """
    backbone_config: BackboneConfig = policy_config.backbone
    if backbone_config.kind != 'tiny':
        raise PretrainError(f'only the tiny backbone is pretrained here, the config has '
                            f'backbone.kind={backbone_config.kind!r}')
    out = Path(out)
    if (out / PRETRAINED_WEIGHTS).exists():
        raise PretrainError(f'{out} already holds a pretrained backbone; choose another output')
    start = time.monotonic()
    dataset = LeRobotDataset(dataset_dir)
    cameras = policy_config.camera_names
    bank = load_frames(dataset, cameras, policy_config.image_size, config.frames, progress,
                       config.opening_frames, config.opening_share)
    seeded = BackboneConfig(**{**asdict(backbone_config), 'pretrained': None})
    # The same for every seed: the frame each target is taken relative to.
    mean = (resize(bank.images, config.target_size).float() / 127.5 - 1.0).mean(0)
    given_up: list[dict[str, float]] = []
    for restart in range(config.restarts + 1):
        recipe = replace(config, seed=config.seed + restart)
        attempt = _attempt(bank, mean, seeded, len(cameras), policy_config.image_size, recipe,
                           progress)
        if attempt.plateau is None:
            break
        given_up.append({'seed': recipe.seed, 'plateau_image_loss': round(attempt.plateau, 4)})
        log.warning('backbone pretraining, seed %d: the image loss is still %.2f at step %d '
                    '(1.0 = the mean frame; a blind backbone)%s', recipe.seed, attempt.plateau,
                    config.plateau_step,
                    '' if restart == config.restarts else '; starting over with the next seed')
    else:
        raise PretrainError(
            f'the image loss stayed at the mean frame (at least {config.plateau_loss} by step '
            f'{config.plateau_step}) for seeds {[g["seed"] for g in given_up]} '
            f'({[g["plateau_image_loss"] for g in given_up]}): the frozen backbone would not '
            'see the images; try other --seed (a lower --lr did not help on the simulated '
            'frames)')
    backbone, before, losses = attempt.backbone, attempt.before, attempt.losses
    backbone.freeze()
    after = image_sensitivity(backbone, bank, attempt.probe)
    from safetensors.torch import save_file
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / (PRETRAINED_WEIGHTS + '.tmp')
    save_file({k: v.detach().contiguous() for k, v in backbone.state_dict().items()}, str(tmp))
    tmp.replace(out / PRETRAINED_WEIGHTS)
    record = {
        'backbone': asdict(seeded),
        'camera_names': list(cameras), 'image_size': policy_config.image_size,
        'recipe': asdict(recipe), 'seeds_given_up': given_up,
        'dataset': str(dataset_dir),
        'dataset_frames': dataset.num_frames, 'bank_frames': len(bank),
        'image_sensitivity': {'seeded_init': before, 'pretrained': after},
        'final_loss': losses[-1], 'losses': losses,
        'seconds': round(time.monotonic() - start, 1),
        'machine': f'{platform.processor() or platform.machine()}, '
                   f'{torch.get_num_threads()} threads',
    }
    (out / RECIPE_FILE).write_text(json.dumps(record, indent=2) + '\n')
    return record
