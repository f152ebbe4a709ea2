# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Frozen backbones behind one interface (base.Backbone): ``tiny`` and ``qwen3vl``."""
from __future__ import annotations

from remem_vla_ros.model.backbones.base import Backbone, Prompt
from remem_vla_ros.model.config import BackboneConfig

__all__ = ['Backbone', 'Prompt', 'build_backbone']


def build_backbone(config: BackboneConfig, num_views: int, image_size: int,
                   load_pretrained: bool = True) -> Backbone:
    """The backbone named by ``config.kind``; transformers is imported only for qwen3vl.

    :param load_pretrained: tiny only: read ``config.pretrained``; False when a policy
        checkpoint brings the backbone's weights itself.
    """
    if config.kind == 'tiny':
        from remem_vla_ros.model.backbones.tiny import TinyBackbone
        return TinyBackbone(config, num_views, image_size, load_pretrained)
    from remem_vla_ros.model.backbones.qwen3vl import Qwen3VLBackbone
    return Qwen3VLBackbone(config)
