# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The tiny backbone's pretraining recipe (training/backbone_pretraining.py runs it).

Standard library only, so ``remem-vla pretrain-backbone --help`` reads its defaults from here
without importing torch.
"""
from __future__ import annotations

from dataclasses import dataclass


class PretrainError(ValueError):
    """Pretraining cannot start; the message names what to fix."""


@dataclass(frozen=True)
class PretrainConfig:
    """The recipe; every field is in pretrain.json."""

    steps: int = 3000
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 0.01
    readouts: int = 48           # R; the tiny policy has 8 + 8 + 32 queries
    decoded_readouts: int = 4    # how many of the R each sample's image loss decodes (CPU cost)
    target_size: int = 32        # views are reconstructed at target_size x target_size
    carry_weight: float = 1.0
    # The carried vectors' scale grows linearly from 0 to full over this share of the steps.
    # Fed at full scale from step 0 they randomise the readouts' attention before it has
    # learnt where to look, and the decoders settle on the mean frame: all six such runs on
    # the sequential and long_horizon frames did (BENCHMARKS.md, thirty-fourth attempt).
    # 0: full scale from the start (the recipe before).
    carry_ramp: float = 1 / 3
    # Passes per sample, each on a fresh frame and fed the EMA of the last pass's output and
    # what it was fed (b = carry_beta, the policy's memory update); every pass decodes the
    # vector the first was fed. 1: one pass, the carry of a single write. A long wait takes
    # many writes; on long_horizon 2 passes kept its cue in the chunk memory no longer than 1
    # (0.53 and 0.58 at the touch 51 s on; BENCHMARKS.md, fiftieth attempt).
    carry_steps: int = 1
    carry_beta: float = 0.5
    # Weight of the text objective: the first decoded_readouts outputs decode the instruction's
    # bytes. Without it the readouts need not read the instruction, and sequential's six
    # orders differed by 0.02-0.11 % at the policy's rows (with it 50-103 % at the action rows;
    # BENCHMARKS.md, thirty-fourth attempt). 0: images and carry alone.
    text_weight: float = 1.0
    frames: int = 8000           # the frame bank: this many frames, spread over every episode
    # A share of the bank drawn from every episode's first opening_frames frames instead (0:
    # none). The memory tasks show what is to be remembered there (the cue light, on for 3 %
    # of a long_horizon episode; the block on its start pad); a backbone pretrained on evenly
    # spread frames keeps little of the light. On long_horizon, 40 frames and share 0.3 made
    # its colours 0.7-2.4 % apart at the memory rows (evenly spread 0.3-0.5 %) and the start
    # pads 1.0-1.3 % (4.0-4.4 %): BENCHMARKS.md, thirty-fourth attempt.
    opening_frames: int = 0
    opening_share: float = 0.0
    seed: int = 0
    # Some seeds never leave the trivial solution, the mean frame (normalised image loss about
    # 1.0), and the frozen backbone is then blind (BENCHMARKS.md, thirty-first attempt): a run
    # whose image loss averages plateau_loss or more over the logged steps in
    # (plateau_step / 2, plateau_step] stops there and starts over with the next seed, at most
    # restarts times. Runs of plateau_step steps or fewer are not checked.
    plateau_step: int = 500
    plateau_loss: float = 0.85
    restarts: int = 2

    def __post_init__(self) -> None:
        for name in ('steps', 'batch_size', 'readouts', 'decoded_readouts', 'target_size',
                     'frames', 'carry_steps'):
            if getattr(self, name) < 1:
                raise PretrainError(f'{name} must be >= 1, got {getattr(self, name)}')
        if self.decoded_readouts > self.readouts:
            raise PretrainError(f'decoded_readouts ({self.decoded_readouts}) must be <= '
                                f'readouts ({self.readouts})')
        if self.opening_frames < 0 or not 0 <= self.opening_share < 1:
            raise PretrainError(f'need opening_frames >= 0 and opening_share in [0, 1), got '
                                f'{self.opening_frames}, {self.opening_share}')
        if (self.opening_share > 0) != (self.opening_frames > 0):
            raise PretrainError('opening_frames and opening_share go together: give both or '
                                f'neither (got {self.opening_frames}, {self.opening_share})')
        if not 0 <= self.carry_ramp < 1:
            raise PretrainError(f'carry_ramp must be in [0, 1), got {self.carry_ramp}')
        if not 0 < self.carry_beta <= 1:
            raise PretrainError(f'carry_beta must be in (0, 1], got {self.carry_beta}')
        if not self.text_weight >= 0:
            raise PretrainError(f'text_weight must be >= 0, got {self.text_weight}')
        if self.lr <= 0:
            raise PretrainError(f'lr must be > 0, got {self.lr}')
        if not self.plateau_loss > 0:
            raise PretrainError(f'plateau_loss must be > 0 (the mean frame is 1.0), got '
                                f'{self.plateau_loss}')
        if self.plateau_step < 1 or self.restarts < 0:
            raise PretrainError(f'need plateau_step >= 1 and restarts >= 0, got '
                                f'{self.plateau_step}, {self.restarts}')
