# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""ReMem-VLA: the whole model and the one API training and deployment share (paper section 3).

One tick for a batch of B samples, each at its own episode step::

    images (B, V, H, W, 3) uint8, instructions
          |                      Q_a (N_a)  Q_i (N_i)  Q_f(t) (N_f)  Q_c(t) (N_c)   <- memory
          v                          |          |           |             |
    frozen backbone  [prompt ......  | queries last ------------------------]
          |
          +-> H_a, H_i, Qt_f, Qt_c  (B, N, D) at the query positions
                                                  |
                memory.advance: Qt_f, Qt_c -> Q_f(t+1), Q_c(t+1)   (detached, fixed EMA)
          |
    connector (bidirectional)  -> features per query set (B, N_g, W)
          |                                  |
    action head: DDPM loss / DDIM chunk      image head: POP reconstruction of a past frame
    (B, K, A), normalised to [-1, 1]         (B, S, S, 3)

``compute_loss(batch, memory)`` and ``sample_actions(observation, memory)`` run the same
``_tick``, so memory evolves identically in training and inference (a test streams an episode
through both). Memory resets at episode boundaries are the caller's: ``reset_memory(state, mask)``.
"""
from __future__ import annotations

from typing import Any

import torch
from torch import nn

from remem_vla_ros.model.backbones import build_backbone
from remem_vla_ros.model.config import ConfigError, PolicyConfig
from remem_vla_ros.model.connector import Connector
from remem_vla_ros.model.heads import ActionHead, PastImageHead, resize
from remem_vla_ros.model.memory import MemoryState, RecurrentMemory
from remem_vla_ros.model.normalization import RangeNormalizer


class ReMemVLA(nn.Module):
    """The policy: frozen backbone, four query sets, memory, connector, two heads."""

    def __init__(self, config: PolicyConfig, load_pretrained: bool = True) -> None:
        """:param load_pretrained: read a tiny backbone's ``backbone.pretrained`` weights; False
            when a checkpoint brings them (checkpoint.load_checkpoint)."""
        super().__init__()
        self.config = config
        self.backbone = build_backbone(config.backbone, len(config.camera_names),
                                       config.image_size, load_pretrained)
        D = self.backbone.width
        if D != config.memory.width:
            raise ConfigError(f'memory.width ({config.memory.width}) must equal the backbone '
                              f'hidden size ({D}) of {config.backbone.identity}')
        q = config.queries
        # Small init: the queries enter the backbone among token embeddings of similar norm.
        self.action_queries = nn.Parameter(torch.randn(q.num_action, D) * 0.02)
        self.hindsight_queries = nn.Parameter(torch.randn(q.num_hindsight, D) * 0.02)
        self.memory = RecurrentMemory(config.memory)
        self.group_sizes = (q.num_action, q.num_hindsight, config.memory.num_frame,
                            config.memory.num_chunk)
        # With connector.read_memory_state the fed memory states follow as two more sets.
        memory_states = (config.memory.num_frame, config.memory.num_chunk) \
            if config.connector.read_memory_state else ()
        self.connector = Connector(config.connector, D, self.group_sizes + memory_states)
        self.action_head = ActionHead(config.action_head, config.action_dim,
                                      config.connector.width,
                                      config.state_dim if config.state_conditions else None)
        self.image_head = (PastImageHead(config.image_head, config.connector.width)
                           if config.image_head.enabled else None)
        self.action_normalizer = RangeNormalizer(self._action_stats_shape)
        self.state_normalizer = RangeNormalizer(config.state_dim)

    @property
    def _action_stats_shape(self) -> int | tuple[int, int]:
        """Relative chunks get a range per chunk step (see RangeNormalizer)."""
        c = self.config
        return (c.action_head.chunk_size, c.action_dim) if c.action_frame == 'relative' \
            else c.action_dim

    def _shift_joints(self, chunk: torch.Tensor, state: torch.Tensor | None,
                      sign: int) -> torch.Tensor:
        """The chunk's joints minus (sign -1) or plus (+1) the current joint state: between
        the robot's absolute chunk and what the head models (identity when 'absolute')."""
        joints = self.config.shifted_joints
        if joints == 0:
            return chunk
        offset = torch.zeros_like(chunk[:, :1])
        offset[..., :joints] = state[:, None, :joints].to(chunk.dtype)
        return chunk + sign * offset

    # -- memory ------------------------------------------------------------------------------

    def initial_memory(self, batch_size: int) -> MemoryState:
        return self.memory.initial_state(batch_size, self.action_queries.device)

    def reset_memory(self, state: MemoryState, mask: torch.Tensor) -> MemoryState:
        """Hard-reset the samples where ``mask`` (B,) is true (a new episode starts there)."""
        return self.memory.reset(state, mask)

    def set_normalization(self, action: dict[str, list[float]],
                          state: dict[str, list[float]] | None = None) -> None:
        """Dataset stats ``{'min': [...], 'max': [...]}``; they travel in the checkpoint. For
        action_frame 'relative' the action stats are per chunk step, (K, A) nested lists
        (``data.stats.chunk_range``)."""
        self.action_normalizer = RangeNormalizer(self._action_stats_shape, action['min'],
                                                 action['max']).to(self.action_queries.device)
        if state is not None:
            self.state_normalizer = RangeNormalizer(self.config.state_dim, state['min'],
                                                    state['max']).to(self.action_queries.device)

    # -- one tick ----------------------------------------------------------------------------

    def _queries(self, memory: MemoryState) -> tuple[tuple[torch.Tensor, torch.Tensor],
                                                     torch.Tensor]:
        """The memory queries fed this tick, and all queries in sequence order (B, N, D)."""
        B = memory.batch_size
        fed = self.memory.queries(memory)
        return fed, torch.cat([self.action_queries.expand(B, -1, -1),
                               self.hindsight_queries.expand(B, -1, -1), *fed], 1)

    def _tick(self, images: torch.Tensor, instructions: list[str], memory: MemoryState
              ) -> tuple[tuple[torch.Tensor, ...], MemoryState]:
        """Backbone + memory step + connector. :return: features per query set, new memory."""
        c = self.config
        if images.ndim != 5 or images.shape[1] != len(c.camera_names):
            raise ValueError(f'images must be (B, V={len(c.camera_names)}, H, W, 3) for cameras '
                             f'{c.camera_names}, got {tuple(images.shape)}')
        hidden, fed, new_memory = self._backbone_step(images, instructions, memory)
        return self._connect(hidden, fed), new_memory

    def _connect(self, hidden: torch.Tensor, fed: tuple[torch.Tensor, torch.Tensor]
                 ) -> tuple[torch.Tensor, ...]:
        """The connector on the backbone's rows (and, with connector.read_memory_state, the
        memory queries ``fed`` this tick): features per query set, action and hindsight first."""
        if self.config.connector.read_memory_state:
            hidden = torch.cat([hidden, *fed], 1)
        return self.connector(hidden)

    def _backbone_step(self, images: torch.Tensor, instructions: list[str], memory: MemoryState
                       ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor], MemoryState]:
        """The backbone's rows at every query position (B, N, D), the memory queries fed to it
        (frame, chunk) and the memory after them."""
        if memory.batch_size != images.shape[0]:
            raise ValueError(f'memory holds {memory.batch_size} samples, the batch has '
                             f'{images.shape[0]}')
        fed, queries = self._queries(memory)
        hidden = self.backbone(resize(images, self.config.image_size), instructions, queries)
        _, _, out_frame, out_chunk = hidden.split(self.group_sizes, dim=1)
        return hidden, fed, self.memory.advance(memory, fed, (out_frame, out_chunk))

    @torch.no_grad()
    def advance_memory(self, images: torch.Tensor, instructions: list[str],
                       memory: MemoryState) -> MemoryState:
        """The memory after one tick on these frames, as compute_loss and sample_actions
        advance it, without the connector and heads: a walk that only carries memory forward
        (replayed slot streaming, training/replay.py)."""
        return self._backbone_step(images, instructions, memory)[2]

    def _state(self, data: dict[str, Any], B: int) -> torch.Tensor | None:
        """The normalised state for the action head's condition (None if it takes none);
        checks that a config using the state got one."""
        if not self.config.use_state:
            return None
        state = data.get('state')
        if state is None or tuple(state.shape) != (B, self.config.state_dim):
            raise ValueError(f'use_state needs state (B={B}, {self.config.state_dim}), got '
                             f'{None if state is None else tuple(state.shape)}')
        if not self.config.state_input:
            return None
        return self.state_normalizer.normalize(state.float())

    def compute_loss(self, batch: dict[str, Any], memory: MemoryState
                     ) -> tuple[dict[str, torch.Tensor], MemoryState]:
        """Training losses for one tick of every sample.

        :param batch: ``images`` (B, V, H, W, 3) uint8; ``instructions`` list[str]; ``actions``
            (B, K, A) in robot units; optional ``action_mask`` (B, K) bool (False on steps padded
            past the episode end), ``state`` (B, S), ``loss_weight`` (B,) per-sample action-loss
            weights, ``pop_target`` (B, H, W, 3) uint8 (the past frame to reconstruct) with
            optional ``pop_mask`` (B,).
        :return: ``{'loss', 'action', 'image'}`` scalars and the memory for the next tick.
        """
        c = self.config
        images = batch['images']
        B = images.shape[0]
        actions = batch['actions']
        if tuple(actions.shape) != (B, c.action_head.chunk_size, c.action_dim):
            raise ValueError(f'actions must be (B={B}, K={c.action_head.chunk_size}, '
                             f'A={c.action_dim}), got {tuple(actions.shape)}')
        mask = batch.get('action_mask')
        if mask is None:
            mask = torch.ones(actions.shape[:2], dtype=torch.bool, device=actions.device)
        # The mask is True on a prefix (steps past the episode end are False). Those steps are
        # excluded from the loss, but the denoiser attends across steps, so they are also
        # overwritten with the last real action (the robot holds still): whatever the caller
        # padded with cannot leak in.
        last = (mask.long().cumsum(1) - 1).clamp(min=0)                             # (B, K)
        actions = torch.where(mask[..., None], actions,
                              actions.gather(1, last[..., None].expand_as(actions)))
        (f_action, f_hindsight, *_), new_memory = self._tick(images, batch['instructions'],
                                                             memory)
        cond = self.action_head.condition(f_action, self._state(batch, B))
        target = self._shift_joints(actions.float(), batch.get('state'), -1)
        action_loss = self.action_head.loss(
            self.action_normalizer.normalize(target).clamp(-1, 1), mask, cond,
            batch.get('loss_weight'))
        image_loss = torch.zeros((), device=action_loss.device)
        if self.image_head is not None and batch.get('pop_target') is not None:
            pop_mask = batch.get('pop_mask')
            if pop_mask is None:
                pop_mask = torch.ones(B, dtype=torch.bool, device=images.device)
            image_loss = self.image_head.loss(f_hindsight, batch['pop_target'], pop_mask)
        loss = action_loss + c.image_head.loss_weight * image_loss
        return {'loss': loss, 'action': action_loss.detach(), 'image': image_loss.detach()}, \
            new_memory

    @torch.no_grad()
    def sample_actions(self, observation: dict[str, Any], memory: MemoryState,
                       generator: torch.Generator | None = None, return_pop: bool = False,
                       steps: int | None = None
                       ) -> tuple[torch.Tensor, MemoryState, dict[str, torch.Tensor]]:
        """One inference tick: a chunk of actions in robot units.

        :param observation: ``images`` (B, V, H, W, 3) uint8, ``instructions`` list[str], and
            ``state`` (B, S) when the config uses proprioception.
        :param generator: seeds the DDIM noise; the same generator state gives the same chunk.
        :param return_pop: also return the POP reconstruction, ``extras['pop']`` (B, S, S, 3)
            uint8.
        :param steps: DDIM steps, default the config's.
        :return: chunk (B, K, A), the memory for the next tick, extras.
        """
        images = observation['images']
        (f_action, f_hindsight, *_), new_memory = self._tick(
            images, observation['instructions'], memory)
        cond = self.action_head.condition(f_action, self._state(observation, images.shape[0]))
        chunk = self.decode_chunk(cond, observation.get('state'), generator, steps)
        extras: dict[str, torch.Tensor] = {}
        if return_pop and self.image_head is not None:
            pop = self.image_head(f_hindsight)
            extras['pop'] = ((pop.clamp(-1, 1) + 1) * 127.5).round().to(torch.uint8)
        return chunk, new_memory, extras

    @torch.no_grad()
    def decode_chunk(self, condition: torch.Tensor, state: torch.Tensor | None,
                     generator: torch.Generator | None = None, steps: int | None = None
                     ) -> torch.Tensor:
        """The action head's condition (B, M, W) -> a chunk (B, K, A) in robot units, by DDIM
        (``state`` (B, S) re-bases a relative action frame; None for an absolute one)."""
        return self._shift_joints(self.action_normalizer.unnormalize(
            self.action_head.sample(condition, generator, steps)), state, +1)

    @torch.no_grad()
    def memory_norms(self, observation: dict[str, Any]) -> dict[str, float]:
        """Mean row norms of what the memory feeds back (Qt, after the backbone's final norm)
        next to the token-embedding rows and the learnable queries it sits among."""
        images = resize(observation['images'], self.config.image_size)
        fed, queries = self._queries(self.initial_memory(images.shape[0]))
        hidden = self.backbone(images, observation['instructions'], queries)
        out = torch.cat(hidden.split(self.group_sizes, dim=1)[2:], 1)
        return {'embedding_rows': self.backbone.embedding_norm(),
                'memory_queries': float(torch.cat(fed, 1).norm(dim=-1).mean()),
                'fed_back_qt': float(out.norm(dim=-1).mean())}

    @torch.no_grad()
    def trace(self, observation: dict[str, Any], memory: MemoryState) -> dict[str, Any]:
        """One tick's intermediate tensors, for probes (experiments/pad_probe.py): the backbone's
        outputs at every query position (B, N, D), the connector's action and hindsight
        features (B, N_a, W), (B, N_i, W) and the action head's condition (B, M, W); and
        ``next_memory``, the memory this tick leaves (as ``sample_actions`` returns it), so a
        probe that walks an episode need not run the tick twice."""
        hidden, fed, next_memory = self._backbone_step(observation['images'],
                                                       observation['instructions'], memory)
        action_features, hindsight_features, *_ = self._connect(hidden, fed)
        condition = self.action_head.condition(
            action_features, self._state(observation, hidden.shape[0]))
        return {'backbone': hidden, 'action_features': action_features,
                'hindsight_features': hindsight_features, 'condition': condition,
                'next_memory': next_memory}

    # -- bookkeeping -------------------------------------------------------------------------

    def parameter_counts(self) -> dict[str, int]:
        trainable = sum(p.numel() for p in self.parameters() if p.requires_grad)
        frozen = sum(p.numel() for p in self.parameters() if not p.requires_grad)
        return {'trainable': trainable, 'frozen': frozen}

    def trainable_parameters(self) -> list[nn.Parameter]:
        """What an optimizer gets: never a backbone parameter."""
        return [p for name, p in self.named_parameters()
                if p.requires_grad and not name.startswith('backbone.')]
