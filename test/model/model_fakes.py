# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Tiny model configs and fake observations shared by the model tests."""
import torch

from remem_vla_ros.model.config import PolicyConfig, preset

# Small enough that a tick takes a few ms: 32x32 views (4 patches each), chunks of 4, chunk
# memory every 3 ticks, 4 DDIM steps. Memory semantics are the real ones.
SMALL = {'image_size': 32, 'action_head.chunk_size': 4, 'memory.chunk_interval': 3,
         'memory.num_queries': 8, 'queries.num_action': 4, 'queries.num_hindsight': 4,
         'action_head.sample_steps': 4, 'image_head.image_size': 16}


def small_config(name: str = 'tiny', **overrides) -> PolicyConfig:
    return preset(name).replace(**{**SMALL, **overrides})


def fake_batch(config: PolicyConfig, B: int = 3, seed: int = 0, size: int | None = None
               ) -> dict:
    """A training batch with random uint8 views, actions in joint units, and POP targets."""
    g = torch.Generator().manual_seed(seed)
    size = size or config.image_size
    V = len(config.camera_names)
    return {
        'images': torch.randint(0, 256, (B, V, size, size, 3), dtype=torch.uint8, generator=g),
        'instructions': ['put the block back', 'press the button', 'push it twice'][:B]
        + ['x'] * max(0, B - 3),
        'actions': torch.rand(B, config.action_head.chunk_size, config.action_dim,
                              generator=g) * 2 - 1,
        'pop_target': torch.randint(0, 256, (B, size, size, 3), dtype=torch.uint8, generator=g),
        'state': torch.rand(B, config.state_dim, generator=g),
    }
