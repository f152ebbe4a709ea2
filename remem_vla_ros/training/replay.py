# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Replayed slot streaming (``replay_frames=N``; off by default, not in the paper).

In plain slot streaming the loss reads the frames the slots walk this step. A slot walks one
episode frame by frame, so a phase of the task that only memory can decide (the spatial
return: which pad) reaches the loss as a run of consecutive steps from one episode, one answer,
then a run from another. With 8 slots the head learned the answer of the latest run, not the
mapping from memory to the answer: fed its own training demos it chose the return pad by its
noise (BENCHMARKS.md, the memory ablation's eighth attempt).

Here the slots still walk every episode in order from a reset, so every memory state is exact,
but the walk only carries the memory forward (no connector, no heads, no gradient). Each walked
frame goes into this ring of the last N frames together with the memory state it was fed, and
the loss reads frames drawn at random from the ring. The recurrence is gradient-free with
truncated BPTT horizon 1, so a frame's loss needs nothing from the past but that detached state:
drawing frames out of order changes only which frames share a step. The price: the stored
states were computed by weights up to N / B steps old, and the ring is part of the training
state: each checkpoint's ring file (the newest checkpoint's only, it is large) lets a resumed
run draw exactly what an uninterrupted one would.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors import safe_open
from safetensors.torch import save_file

from remem_vla_ros.model.memory import MemoryState

# The batch entries stored per frame (tensors with the frame on dim 0); 'instructions' is a
# list and is kept beside them.
_KEYS = ('images', 'actions', 'action_mask', 'state', 'loss_weight', 'pop_target')
_MEMORY = ('step', 'frame', 'chunk', 'chunk_capture')
RING_FILE = 'replay_ring.rank{rank}.safetensors'     # beside a checkpoint's training state


class ReplayBuffer:
    """A ring of the last ``capacity`` walked frames and the memory each was fed."""

    def __init__(self, capacity: int, seed: int = 0) -> None:
        if capacity < 1:
            raise ValueError(f'replay capacity must be >= 1, got {capacity}')
        self.capacity = capacity
        self.size = 0
        self.next = 0                       # where the next frame is written
        self.tensors: dict[str, torch.Tensor] = {}
        self.instructions: list[str] = [''] * capacity
        self.generator = torch.Generator().manual_seed(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, batch: dict[str, Any], memory: MemoryState) -> None:
        """Store every row of ``batch`` (a compute_loss batch) with its fed ``memory``."""
        rows = len(batch['instructions'])
        if rows > self.capacity:
            raise ValueError(f'a batch of {rows} frames does not fit a replay ring of '
                             f'{self.capacity}: raise replay_frames')
        entries = {k: batch[k] for k in _KEYS if batch.get(k) is not None}
        entries.update({f'memory.{k}': getattr(memory, k) for k in _MEMORY})
        if not self.tensors:
            self.tensors = {k: torch.zeros((self.capacity, *v.shape[1:]), dtype=v.dtype,
                                           device=v.device) for k, v in entries.items()}
        if entries.keys() != self.tensors.keys():
            raise ValueError(f'replay batch holds {sorted(entries)}, the ring '
                             f'{sorted(self.tensors)}')
        where = (self.next + torch.arange(rows)) % self.capacity
        for k, v in entries.items():
            self.tensors[k][where.to(v.device)] = v.detach()
        for i, text in zip(where.tolist(), batch['instructions']):
            self.instructions[i] = text
        self.next = (self.next + rows) % self.capacity
        self.size = min(self.size + rows, self.capacity)

    def sample(self, rows: int) -> tuple[dict[str, Any], MemoryState]:
        """``rows`` frames drawn uniformly (with replacement) from the ring: a compute_loss
        batch and the memory state each was fed."""
        if self.size == 0:
            raise ValueError('the replay ring is empty: add a walked batch first')
        index = torch.randint(self.size, (rows,), generator=self.generator)
        picked = {k: v[index.to(v.device)] for k, v in self.tensors.items()}
        batch: dict[str, Any] = {k: picked[k] for k in _KEYS if k in picked}
        batch['instructions'] = [self.instructions[i] for i in index.tolist()]
        memory = MemoryState(**{k: picked[f'memory.{k}'] for k in _MEMORY})
        return batch, memory

    def save(self, path: Path) -> None:
        """The ring as it is (frames, memories, write position, the draw generator)."""
        tensors = {k: v.detach().cpu().contiguous() for k, v in self.tensors.items()}
        tensors['generator'] = self.generator.get_state()
        save_file(tensors, str(path), metadata={
            'capacity': str(self.capacity), 'size': str(self.size), 'next': str(self.next),
            'instructions': json.dumps(self.instructions)})

    def load(self, path: Path, device: torch.device) -> None:
        """Restore what :meth:`save` wrote. :raises ValueError: a ring of another capacity."""
        with safe_open(str(path), 'pt') as f:
            meta = f.metadata()
            if int(meta['capacity']) != self.capacity:
                raise ValueError(f'{path} holds a replay ring of {meta["capacity"]} frames, '
                                 f'this run has replay_frames={self.capacity}: resume with '
                                 f'the same replay_frames')
            loaded = {k: f.get_tensor(k) for k in f.keys()}
        self.generator.set_state(loaded.pop('generator'))
        self.tensors = {k: v.to(device) for k, v in loaded.items()}
        self.size, self.next = int(meta['size']), int(meta['next'])
        self.instructions = json.loads(meta['instructions'])
