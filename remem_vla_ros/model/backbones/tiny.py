# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""A tiny frozen VLM for CPU: a ViT per view and a causal transformer over bytes, images, queries.

Sequence per sample (left padded, like the Qwen path):

    [pad ... | instruction bytes | view 0 patches | view 1 patches | ... | N queries]

The init is seeded and deterministic and the weights are frozen; a checkpoint stores them, so a
policy trained on it reloads exactly. Positions are learned-free sinusoids counted from the first
real token, so left padding does not shift them.

A seeded random init is nearly blind: its outputs at the query positions change by well under
1 % between frames (BENCHMARKS.md, "Memory ablation"). ``backbone.pretrained`` names a directory
written by ``remem-vla pretrain-backbone`` (training/backbone_pretraining.py): weights learned
self-supervised on simulated frames, loaded here and then frozen like the seeded ones. It may
also name a policy checkpoint directory, whose frozen backbone is then reused: a fresh clone has
the committed checkpoint but not the pretraining directory it was trained from.
"""
from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from remem_vla_ros.model.backbones.base import Backbone, Prompt, seeded
from remem_vla_ros.model.checkpoint import WEIGHTS_FILE
from remem_vla_ros.model.config import BackboneConfig
from remem_vla_ros.model.embeddings import sinusoid

BYTE_VOCAB = 256
PRETRAINED_WEIGHTS = 'backbone.safetensors'   # in a ``remem-vla pretrain-backbone`` directory


class Block(nn.Module):
    """Pre-norm transformer block; attention over an optional cached prefix."""

    def __init__(self, width: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(width)
        self.qkv = nn.Linear(width, 3 * width)
        self.proj = nn.Linear(width, width)
        self.norm2 = nn.LayerNorm(width)
        self.mlp = nn.Sequential(nn.Linear(width, 4 * width), nn.GELU(),
                                 nn.Linear(4 * width, width))

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None,
                prefix: tuple[torch.Tensor, torch.Tensor] | None = None
                ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """x (B, T, D); mask (B, 1, T, S) bool, True = may attend; S = prefix + T.

        :return: the block output and this call's (k, v), (B, H, T, D/H) each.
        """
        B, T, D = x.shape
        q, k, v = self.qkv(self.norm1(x)).view(B, T, 3, self.heads, D // self.heads).unbind(2)
        q, k, v = (t.transpose(1, 2) for t in (q, k, v))      # (B, H, T, D/H)
        keys, values = k, v
        if prefix is not None:
            keys, values = torch.cat([prefix[0], k], 2), torch.cat([prefix[1], v], 2)
        y = F.scaled_dot_product_attention(q, keys, values, attn_mask=mask)
        x = x + self.proj(y.transpose(1, 2).reshape(B, T, D))
        x = x + self.mlp(self.norm2(x))
        return x, (k, v)


class TinyBackbone(Backbone):
    """The ``tiny`` backbone: frozen (seeded or pretrained), a few ms per tick on a laptop CPU."""

    def __init__(self, config: BackboneConfig, num_views: int, image_size: int,
                 load_pretrained: bool = True) -> None:
        """:param load_pretrained: read ``config.pretrained``'s weights; a policy checkpoint
            stores the backbone's weights itself and passes False, so it loads without them."""
        super().__init__(config)
        D, H = config.width, config.heads
        self.num_views = num_views
        self.image_size = image_size
        self.patches_per_view = (image_size // config.patch_size) ** 2
        with seeded(config.seed):
            self.patch_embed = nn.Conv2d(3, D, config.patch_size, stride=config.patch_size)
            self.view_embed = nn.Parameter(torch.randn(num_views, 1, D) * 0.02)
            self.vision = nn.ModuleList(Block(D, H) for _ in range(config.vision_layers))
            self.vision_out = nn.Linear(D, D)
            self.byte_embed = nn.Embedding(BYTE_VOCAB, D)
            nn.init.normal_(self.byte_embed.weight, std=0.02)
            self.layers = nn.ModuleList(Block(D, H) for _ in range(config.layers))
            self.norm = nn.LayerNorm(D)
        if config.pretrained and load_pretrained:
            self.load_pretrained(config.pretrained)
        self.freeze()

    def load_pretrained(self, directory: str) -> None:
        """The weights of a ``pretrain-backbone`` directory, or the backbone's of a policy
        checkpoint directory (its ``backbone.*`` tensors)."""
        from safetensors.torch import load_file
        path = Path(directory) / PRETRAINED_WEIGHTS
        policy = Path(directory) / WEIGHTS_FILE
        if path.is_file():
            tensors = load_file(str(path))
        elif policy.is_file():
            path = policy
            tensors = {name[len('backbone.'):]: value
                       for name, value in load_file(str(policy)).items()
                       if name.startswith('backbone.')}
        else:
            raise FileNotFoundError(
                f'backbone.pretrained={directory}: neither {PRETRAINED_WEIGHTS} (write one with '
                f'remem-vla pretrain-backbone) nor a policy checkpoint\'s {WEIGHTS_FILE} found')
        expected = self.state_dict()
        wrong = sorted(set(expected) ^ set(tensors)) + sorted(
            n for n in set(expected) & set(tensors) if expected[n].shape != tensors[n].shape)
        if wrong:
            raise ValueError(f'{path} does not fit this backbone config (width, layers, views, '
                             f'image size): {wrong[:5]}')
        self.load_state_dict(tensors)

    @property
    def width(self) -> int:
        return self.config.width

    def embedding_norm(self) -> float:
        return float(self.byte_embed.weight.norm(dim=-1).mean())

    def tokenize(self, instructions: list[str], device: torch.device
                  ) -> tuple[torch.Tensor, torch.Tensor]:
        """Left-padded UTF-8 bytes: ids (B, L_text) long, mask (B, L_text) bool."""
        limit = self.config.max_instruction_bytes
        ids = torch.zeros(len(instructions), limit, dtype=torch.long)
        mask = torch.zeros(len(instructions), limit, dtype=torch.bool)
        for i, text in enumerate(instructions):
            data = text.encode('utf-8')
            if len(data) > limit:
                raise ValueError(f'instruction is {len(data)} bytes, the tiny backbone reads at '
                                 f'most backbone.max_instruction_bytes={limit}: {text[:40]!r}...')
            if data:
                ids[i, limit - len(data):] = torch.tensor(list(data))
                mask[i, limit - len(data):] = True
        return ids.to(device), mask.to(device)

    def _image_tokens(self, images: torch.Tensor) -> torch.Tensor:
        """(B, V, H, W, 3) uint8 -> (B, V * P, D)."""
        B, V, Hh, W, _ = images.shape
        if V != self.num_views or Hh != self.image_size or W != self.image_size:
            raise ValueError(f'the tiny backbone was built for {self.num_views} views of '
                             f'{self.image_size}x{self.image_size}, got {V} of {Hh}x{W}')
        x = images.reshape(B * V, Hh, W, 3).permute(0, 3, 1, 2).float() / 127.5 - 1.0
        x = self.patch_embed(x).flatten(2).transpose(1, 2)        # (B*V, P, D)
        x = x + sinusoid(torch.arange(x.shape[1], device=x.device), x.shape[2])
        x = x.view(B, V, -1, x.shape[2]) + self.view_embed         # (B, V, P, D)
        x = x.reshape(B * V, -1, x.shape[3])
        for block in self.vision:
            x, _ = block(x, None)                                  # bidirectional within a view
        return self.vision_out(x).reshape(B, V * x.shape[1], -1)

    def _prompt(self, images: torch.Tensor, instructions: list[str]
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Prompt embeddings (B, L, D) and their validity mask (B, L) bool."""
        ids, text_mask = self.tokenize(instructions, images.device)
        visual = self._image_tokens(images)
        embeds = torch.cat([self.byte_embed(ids), visual], 1)
        mask = torch.cat([text_mask, torch.ones(visual.shape[:2], dtype=torch.bool,
                                                 device=images.device)], 1)
        return embeds, mask

    @staticmethod
    def _attention_mask(valid: torch.Tensor, first: int) -> torch.Tensor:
        """(B, 1, T, S) causal mask for rows first..S-1 over keys 0..S-1, padding hidden."""
        S = valid.shape[1]
        causal = torch.ones(S, S, dtype=torch.bool, device=valid.device).tril()[first:]
        mask = causal[None] & valid[:, None, :]
        # A fully padded row (never read) would make attention NaN; let it see itself.
        mask |= torch.eye(S, dtype=torch.bool, device=valid.device)[first:][None]
        return mask[:, None]

    def _positions(self, valid: torch.Tensor) -> torch.Tensor:
        return (valid.long().cumsum(1) - 1).clamp(min=0)

    def _run(self, x: torch.Tensor, valid: torch.Tensor, first: int,
             cache: list | None) -> tuple[torch.Tensor, list]:
        x = x + sinusoid(self._positions(valid)[:, first:], x.shape[-1])
        mask = self._attention_mask(valid, first)
        new_cache = []
        for i, block in enumerate(self.layers):
            x, kv = block(x, mask, None if cache is None else cache[i])
            new_cache.append(kv)
        return self.norm(x), new_cache

    def encode_prompt(self, images: torch.Tensor, instructions: list[str],
                      num_queries: int) -> Prompt:
        with torch.no_grad():
            embeds, valid = self._prompt(images, instructions)
            _, cache = self._run(embeds, valid, 0, None)
        full = torch.cat([valid, torch.ones(valid.shape[0], num_queries, dtype=torch.bool,
                                            device=valid.device)], 1)
        return Prompt(cache=cache, attention_mask=full,
                      query_positions=torch.arange(valid.shape[1], full.shape[1]))

    def attend(self, prompt: Prompt, queries: torch.Tensor) -> torch.Tensor:
        first = int(prompt.query_positions[0])
        out, _ = self._run(queries.float(), prompt.attention_mask, first, prompt.cache)
        return out

    def full_pass(self, images: torch.Tensor, instructions: list[str],
                  queries: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            embeds, valid = self._prompt(images, instructions)
        return self._query_outputs(embeds, valid, queries)

    def trainable_pass(self, images: torch.Tensor, instructions: list[str],
                       queries: torch.Tensor) -> torch.Tensor:
        """``full_pass`` with gradients into the backbone's own weights, the prompt's included:
        for pretraining it before it is frozen (the policy never calls this)."""
        embeds, valid = self._prompt(images, instructions)
        return self._query_outputs(embeds, valid, queries)

    def _query_outputs(self, embeds: torch.Tensor, valid: torch.Tensor,
                       queries: torch.Tensor) -> torch.Tensor:
        full = torch.cat([valid, torch.ones(queries.shape[:2], dtype=torch.bool,
                                            device=valid.device)], 1)
        out, _ = self._run(torch.cat([embeds, queries.float()], 1), full, 0, None)
        return out[:, -queries.shape[1]:]
