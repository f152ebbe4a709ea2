# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Resumable training state next to a model checkpoint, without pickle.

training_state.safetensors: optimizer moments, every rank's memory state, the torch RNG.
training_state.json: step, scheduler, optimizer hyper-parameters, every rank's stream position.
Together with the model checkpoint this makes a resumed run continue bit for bit.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from remem_vla_ros.model.memory import MemoryState

TENSORS = 'training_state.safetensors'
META = 'training_state.json'
MEMORY_FIELDS = ('step', 'frame', 'chunk', 'chunk_capture')


def save_training_state(directory: Path, *, step: int, optimizer: torch.optim.Optimizer,
                        scheduler: Any, memories: list[MemoryState], streams: list[dict],
                        rng_states: list[torch.Tensor], config: dict[str, Any]) -> None:
    tensors: dict[str, torch.Tensor] = {}
    opt = optimizer.state_dict()
    for index, entry in opt['state'].items():
        for key, value in entry.items():
            tensors[f'optimizer.{index}.{key}'] = torch.as_tensor(value).detach().cpu()
    for rank, memory in enumerate(memories):
        for name in MEMORY_FIELDS:
            tensors[f'memory.{rank}.{name}'] = getattr(memory, name).detach().cpu().contiguous()
    for rank, rng in enumerate(rng_states):
        tensors[f'rng.{rank}'] = rng
    save_file(tensors, str(directory / TENSORS))
    (directory / META).write_text(json.dumps({
        'step': step, 'scheduler': scheduler.state_dict(),
        'optimizer_groups': opt['param_groups'],
        'optimizer_keys': {str(i): sorted(e) for i, e in opt['state'].items()},
        'streams': streams, 'ranks': len(memories), 'config': config}, indent=1))


def load_training_state(directory: Path, optimizer: torch.optim.Optimizer, scheduler: Any,
                        rank: int, device: torch.device) -> dict[str, Any]:
    """Restore optimizer and scheduler; return step, this rank's memory, stream and RNG."""
    meta = json.loads((directory / META).read_text())
    tensors = load_file(str(directory / TENSORS))
    state = {int(i): {k: tensors[f'optimizer.{i}.{k}'].to(device) for k in keys}
             for i, keys in meta['optimizer_keys'].items()}
    for entry in state.values():           # Adam keeps its step counter on the CPU
        if 'step' in entry:
            entry['step'] = entry['step'].cpu()
    optimizer.load_state_dict({'state': state, 'param_groups': meta['optimizer_groups']})
    scheduler.load_state_dict(meta['scheduler'])
    memory = MemoryState(**{name: tensors[f'memory.{rank}.{name}'].to(device)
                            for name in MEMORY_FIELDS})
    return {'step': meta['step'], 'memory': memory, 'stream': meta['streams'][rank],
            'rng': tensors[f'rng.{rank}'], 'ranks': meta['ranks'],
            'config': meta.get('config') or {}}
