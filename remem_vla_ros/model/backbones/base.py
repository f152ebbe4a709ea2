# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The frozen backbone interface (paper section 3.1; DESIGN.md section 4).

images (B, V, H, W, 3) uint8 + instructions + query embeddings (B, N, D) -> hidden states at the
query positions (B, N, D). The queries come last in the sequence under causal attention, so the
prompt (images + instruction) never sees them: it can run once under ``no_grad`` into a KV cache,
and only the query block needs gradients (``encode_prompt`` then ``attend``). ``full_pass`` runs
everything in one sequence; both give the same result, which a test checks.
"""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from remem_vla_ros.model.config import BackboneConfig


@dataclass
class Prompt:
    """A backbone's encoded prompt, ready for one ``attend`` call per tick."""

    cache: Any                       # per-backbone KV cache of the prompt positions
    attention_mask: torch.Tensor     # (B, L + N) 1 = real token, 0 = left padding
    query_positions: torch.Tensor    # positions of the N query slots, backbone-specific layout


class Backbone(nn.Module):
    """Frozen: no parameter ever gets a gradient, and it stays in eval mode."""

    def __init__(self, config: BackboneConfig) -> None:
        super().__init__()
        self.config = config

    def freeze(self) -> None:
        """Called by subclasses once their modules exist."""
        self.requires_grad_(False)
        super().train(False)

    def train(self, mode: bool = True) -> Backbone:
        # A frozen model keeps its inference behaviour whatever the policy's mode.
        return super().train(False)

    @property
    def width(self) -> int:
        """D, the hidden size of the query positions."""
        raise NotImplementedError

    def embedding_norm(self) -> float:
        """Mean L2 norm of the token-embedding rows the queries sit among."""
        raise NotImplementedError

    def encode_prompt(self, images: torch.Tensor, instructions: list[str],
                      num_queries: int) -> Prompt:
        raise NotImplementedError

    def attend(self, prompt: Prompt, queries: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def full_pass(self, images: torch.Tensor, instructions: list[str],
                  queries: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, images: torch.Tensor, instructions: list[str],
                queries: torch.Tensor) -> torch.Tensor:
        """Hidden states (B, N, D) at the query positions, float32."""
        check_inputs(images, instructions, queries, self.width)
        if self.config.prompt_cache:
            return self.attend(self.encode_prompt(images, instructions, queries.shape[1]),
                               queries)
        return self.full_pass(images, instructions, queries)


def check_inputs(images: torch.Tensor, instructions: list[str], queries: torch.Tensor,
                 width: int) -> None:
    if images.dtype != torch.uint8 or images.ndim != 5 or images.shape[-1] != 3:
        raise ValueError(f'images must be (B, V, H, W, 3) uint8, got {tuple(images.shape)} '
                         f'{images.dtype}')
    if len(instructions) != images.shape[0]:
        raise ValueError(f'{len(instructions)} instructions for a batch of {images.shape[0]}')
    if queries.ndim != 3 or queries.shape[0] != images.shape[0] or queries.shape[2] != width:
        raise ValueError(f'queries must be (B={images.shape[0]}, N, D={width}), got '
                         f'{tuple(queries.shape)}')


@contextmanager
def seeded(seed: int) -> Iterator[None]:
    """Module construction inside draws from its own seeded CPU RNG stream (deterministic init,
    independent of and invisible to the caller's RNG)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield
