# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Dual-level, gradient-free recurrent memory queries (paper section 3.2.2).

Per sample, with t the episode step, Qt the backbone's output at the memory query positions:

    frame level, every tick:       Q_f(t) = b_f * Qt_f(t-1) + (1 - b_f) * Q_f(t-1)
    chunk level, when t mod k = 0: Q_c(t) = b_c * Qt_c(t-k) + (1 - b_c) * Q_c(t-k)
                  otherwise:       Q_c(t) = Q_c(t-1)

Qt_c(t-k) is the output captured at the previous boundary. The recurrence is gradient-free
(truncated BPTT with horizon 1): every stored tensor is detached, and no learnable parameter sits
in the propagation path, so learning shapes only what the queries write.

The paper's ``(1 - b)`` term has two readings, both selectable:
- ``ema_state``: Q(t-1) is the previous state; the learnable base queries are Q(0) only.
- ``ema_anchor``: Q(t-1) is read as the learnable base queries, mixed in every tick (they get a
  gradient every tick through that term, which is not part of the recurrence).

Query levels for the ablation, with the total number of memory queries held constant:
``dual`` (half frame, half chunk), ``frame``, ``chunk``, and ``none`` (the same number of plain
learnable queries, never propagated). One batch holds samples at different steps (slot
streaming), so step counters and resets are per sample. Training and inference call the same
``queries`` / ``advance``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import torch
from torch import nn

from remem_vla_ros.model.config import MemoryConfig

__all__ = ['MemoryConfig', 'MemoryState', 'RecurrentMemory']


@dataclass(frozen=True)
class MemoryState:
    """Per-sample memory between ticks; every tensor is detached.

    ``frame`` and ``chunk`` hold what the next queries are made from (the state itself for
    ``ema_state``, the last contributing output for ``ema_anchor``); they are ignored while the
    sample is fresh at that level (step 0 for frame, step < k for chunk), where the learnable
    base queries are used.
    """

    step: torch.Tensor           # (B,) long, the episode step t of the next tick
    frame: torch.Tensor          # (B, N_f, D)
    chunk: torch.Tensor          # (B, N_c, D)
    chunk_capture: torch.Tensor  # (B, N_c, D) Qt_c at the latest boundary

    @property
    def batch_size(self) -> int:
        return self.step.shape[0]


class RecurrentMemory(nn.Module):
    """The learnable base memory queries and the fixed EMA that carries them across ticks."""

    def __init__(self, config: MemoryConfig) -> None:
        super().__init__()
        self.config = config
        # Small init, like the other learnable queries (they enter the backbone as embeddings).
        self.frame_base = nn.Parameter(torch.randn(config.num_frame, config.width) * 0.02)
        self.chunk_base = nn.Parameter(torch.randn(config.num_chunk, config.width) * 0.02)

    def initial_state(self, batch_size: int, device: torch.device | str | None = None
                      ) -> MemoryState:
        c = self.config
        device = device if device is not None else self.frame_base.device
        dtype = self.frame_base.dtype

        def zeros(n: int) -> torch.Tensor:
            return torch.zeros(batch_size, n, c.width, device=device, dtype=dtype)

        return MemoryState(step=torch.zeros(batch_size, dtype=torch.long, device=device),
                           frame=zeros(c.num_frame), chunk=zeros(c.num_chunk),
                           chunk_capture=zeros(c.num_chunk))

    def reset(self, state: MemoryState, mask: torch.Tensor) -> MemoryState:
        """Hard-reset the samples where ``mask`` (B,) is true to the initial state."""
        fresh = self.initial_state(state.batch_size, state.step.device)
        m3 = mask.view(-1, 1, 1)
        return MemoryState(
            step=torch.where(mask, fresh.step, state.step),
            frame=torch.where(m3, fresh.frame, state.frame),
            chunk=torch.where(m3, fresh.chunk, state.chunk),
            chunk_capture=torch.where(m3, fresh.chunk_capture, state.chunk_capture))

    def queries(self, state: MemoryState) -> tuple[torch.Tensor, torch.Tensor]:
        """The memory queries to feed the backbone this tick: (B, N_f, D), (B, N_c, D)."""
        c = self.config
        B = state.batch_size
        frame_base = self.frame_base.expand(B, -1, -1)
        chunk_base = self.chunk_base.expand(B, -1, -1)
        if c.levels == 'none':
            return frame_base, chunk_base
        frame_fresh = (state.step == 0).view(-1, 1, 1)
        chunk_fresh = (state.step < c.chunk_interval).view(-1, 1, 1)
        if c.propagation == 'ema_state':
            frame = state.frame
            chunk = state.chunk
        else:
            frame = c.frame_beta * state.frame + (1 - c.frame_beta) * frame_base
            chunk = c.chunk_beta * state.chunk + (1 - c.chunk_beta) * chunk_base
        return (torch.where(frame_fresh, frame_base, frame),
                torch.where(chunk_fresh, chunk_base, chunk))

    @torch.no_grad()
    def advance(self, state: MemoryState, fed: tuple[torch.Tensor, torch.Tensor],
                outputs: tuple[torch.Tensor, torch.Tensor]) -> MemoryState:
        """The state for the next tick, from this tick's queries and the backbone's outputs.

        :param fed: the (frame, chunk) queries fed this tick, from ``queries``.
        :param outputs: Qt_f(t) (B, N_f, D) and Qt_c(t) (B, N_c, D) at the memory positions.
        :return: a detached state with step t + 1.
        """
        c = self.config
        if c.levels == 'none':
            return replace(state, step=state.step + 1)
        fed_frame, fed_chunk = (q.detach() for q in fed)
        # feedback_scale is a fixed constant, not learned: it keeps the recurrence gradient-free.
        out_frame, out_chunk = (o.detach() * c.feedback_scale for o in outputs)
        t = state.step
        if c.propagation == 'ema_state':
            frame = c.frame_beta * out_frame + (1 - c.frame_beta) * fed_frame
        else:
            frame = out_frame
        at_boundary = (t % c.chunk_interval == 0).view(-1, 1, 1)
        capture = torch.where(at_boundary, out_chunk, state.chunk_capture)
        next_is_boundary = ((t + 1) % c.chunk_interval == 0).view(-1, 1, 1)
        if c.propagation == 'ema_state':
            # Q_c(t+1-k) is the chunk state in force now, i.e. the chunk queries fed this tick.
            updated = c.chunk_beta * capture + (1 - c.chunk_beta) * fed_chunk
            chunk = torch.where(next_is_boundary, updated, fed_chunk)
        else:
            chunk = torch.where(next_is_boundary, capture, state.chunk)
        return MemoryState(step=t + 1, frame=frame, chunk=chunk, chunk_capture=capture)
