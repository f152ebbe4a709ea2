# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Qwen3-VL as the frozen backbone, through transformers (pinned; see REFERENCE.md).

Per sample, left padded so the queries are always the last N positions:

    <|im_start|>user\\n  (<|vision_start|> <|image_pad|> x 64 <|vision_end|>) x V
    instruction <|im_end|>\\n<|im_start|>assistant\\n  [query placeholder x N]

The placeholder rows of the embedded ids are overwritten with the query embeddings. 3-D M-RoPE
positions come from ``get_rope_index`` on the whole id sequence and are always passed explicitly:
without them transformers falls back to 1-D positions or stale ``rope_deltas`` and the image
tokens lose their grid. Pixels go through a pure-torch patchify that equals Qwen's image
processor bit for bit (a test compares them), because its processor class needs torchvision.
"""
from __future__ import annotations

import torch
from transformers import AutoTokenizer, Qwen3VLConfig, Qwen3VLModel
from transformers.cache_utils import DynamicCache

from remem_vla_ros.model.backbones.base import Backbone, Prompt, seeded
from remem_vla_ros.model.backbones.byte_tokenizer import byte_level_tokenizer
from remem_vla_ros.model.config import BackboneConfig

PATCH = 16           # Qwen3-VL's vision patch
TEMPORAL_PATCH = 2   # a still image is repeated along this temporal axis
MERGE = 2            # 2x2 patches merge into one LLM token
MEAN = STD = 0.5     # Qwen3-VL's image normalisation
# Qwen3-VL's processor upscales anything smaller (its size.shortest_edge); pretrained weights
# saw only images at least this large, so smaller ones are refused rather than silently differ.
MIN_PIXELS = 256 * 256


def patchify(images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, H, W, 3) uint8 -> pixel values (N * H/16 * W/16, 1536) and grid_thw (N, 3).

    The same numbers as Qwen2VLImageProcessor for images whose sides are multiples of 32 and
    whose area is inside its pixel bounds (no resize happens then): rescale, normalise, group
    2x2 patches of 16x16 together, repeat along a temporal axis of 2.
    """
    N, H, W, C = images.shape
    if H % (PATCH * MERGE) or W % (PATCH * MERGE):
        raise ValueError(f'Qwen3-VL images must have sides that are multiples of '
                         f'{PATCH * MERGE}, got {H}x{W}')
    x = (images.float() / 255.0 - MEAN) / STD
    x = x.permute(0, 3, 1, 2)                                               # (N, C, H, W)
    x = x.reshape(N, C, H // 32, MERGE, PATCH, W // 32, MERGE, PATCH)
    x = x.permute(0, 2, 5, 3, 6, 1, 4, 7)              # (N, H/32, W/32, 2, 2, C, 16, 16)
    x = x.reshape(N, (H // PATCH) * (W // PATCH), C, 1, PATCH, PATCH)
    x = x.expand(-1, -1, -1, TEMPORAL_PATCH, -1, -1)               # still image, T = 2
    pixel_values = x.reshape(N * (H // PATCH) * (W // PATCH), C * TEMPORAL_PATCH * PATCH * PATCH)
    grid = torch.tensor([[1, H // PATCH, W // PATCH]] * N, device=images.device)
    return pixel_values, grid


def random_config(shape: str, tokenizer) -> Qwen3VLConfig:
    """A Qwen3-VL config of the named shape whose special token ids are the tokenizer's."""
    ids = {f'{name}_token_id': tokenizer.convert_tokens_to_ids(token) for name, token in (
        ('image', '<|image_pad|>'), ('video', '<|video_pad|>'),
        ('vision_start', '<|vision_start|>'), ('vision_end', '<|vision_end|>'))}
    if shape == 'tiny':
        text = dict(vocab_size=len(tokenizer), hidden_size=64, intermediate_size=128,
                    num_hidden_layers=2, num_attention_heads=4, num_key_value_heads=2,
                    head_dim=16, max_position_embeddings=4096)
        vision = dict(depth=2, hidden_size=32, intermediate_size=64, num_heads=2,
                      out_hidden_size=64, num_position_embeddings=256,
                      deepstack_visual_indexes=[0, 1])
        section = [4, 2, 2]
    else:  # '2b': the shapes of Qwen3-VL-2B-Instruct (REFERENCE.md), random weights
        text = dict(vocab_size=151936, hidden_size=2048, intermediate_size=6144,
                    num_hidden_layers=28, num_attention_heads=16, num_key_value_heads=8,
                    head_dim=128, max_position_embeddings=262144)
        vision = dict(depth=24, hidden_size=1024, intermediate_size=4096, num_heads=16,
                      out_hidden_size=2048, num_position_embeddings=2304,
                      deepstack_visual_indexes=[5, 11, 17])
        section = [24, 20, 20]
    text.update(rope_parameters=dict(rope_type='default', rope_theta=5_000_000.0,
                                     mrope_section=section, mrope_interleaved=True),
                tie_word_embeddings=True)
    vision.update(patch_size=PATCH, temporal_patch_size=TEMPORAL_PATCH, spatial_merge_size=MERGE)
    return Qwen3VLConfig(text_config=text, vision_config=vision, **ids)


def _dtype(name: str) -> torch.dtype:
    if name == 'auto':
        return torch.bfloat16 if torch.cuda.is_available() else torch.float32
    return getattr(torch, name)


class Qwen3VLBackbone(Backbone):
    """Qwen3VLModel (no LM head), frozen, queries appended after the prompt."""

    def __init__(self, config: BackboneConfig) -> None:
        super().__init__(config)
        dtype = _dtype(config.dtype)
        if config.pretrained:
            self.tokenizer = AutoTokenizer.from_pretrained(config.pretrained)
            self.model = Qwen3VLModel.from_pretrained(config.pretrained, dtype=dtype)
        else:
            self.tokenizer = byte_level_tokenizer()
            with seeded(config.seed):
                self.model = Qwen3VLModel(random_config(config.random_shape, self.tokenizer))
            self.model.to(dtype)
        self.image_token_id = self.model.config.image_token_id
        self.pad_token_id = self.tokenizer.pad_token_id
        self._ids_cache: dict[tuple[str, int, int], tuple[int, ...]] = {}
        self.freeze()

    @property
    def width(self) -> int:
        return self.model.config.text_config.hidden_size

    @property
    def dtype(self) -> torch.dtype:
        return self.model.get_input_embeddings().weight.dtype

    def embedding_norm(self) -> float:
        return float(self.model.get_input_embeddings().weight.float().norm(dim=-1).mean())

    def prompt_text(self, instruction: str, num_views: int, tokens_per_view: int) -> str:
        """The chat-formatted prompt with each image's pad tokens expanded, as the processor."""
        views = ''.join('<|vision_start|>' + '<|image_pad|>' * tokens_per_view + '<|vision_end|>'
                        for _ in range(num_views))
        return f'<|im_start|>user\n{views}{instruction}<|im_end|>\n<|im_start|>assistant\n'

    def _prompt_ids(self, instruction: str, num_views: int, tokens_per_view: int
                    ) -> tuple[int, ...]:
        # One instruction per episode: tokenise once, not every tick.
        key = (instruction, num_views, tokens_per_view)
        if key not in self._ids_cache:
            if len(self._ids_cache) > 1024:
                self._ids_cache.clear()
            text = self.prompt_text(instruction, num_views, tokens_per_view)
            self._ids_cache[key] = tuple(
                self.tokenizer(text, add_special_tokens=False)['input_ids'])
        return self._ids_cache[key]

    def token_ids(self, images: torch.Tensor, instructions: list[str], num_queries: int
                  ) -> tuple[torch.Tensor, torch.Tensor]:
        """Left-padded ids (B, L + N) with N trailing placeholders, and attention mask."""
        B, V, H, W, _ = images.shape
        per_view = (H // PATCH) * (W // PATCH) // (MERGE * MERGE)
        rows = [self._prompt_ids(text, V, per_view) + (self.pad_token_id,) * num_queries
                for text in instructions]
        length = max(len(r) for r in rows)
        ids = torch.full((B, length), self.pad_token_id, dtype=torch.long)
        mask = torch.zeros(B, length, dtype=torch.long)
        for i, row in enumerate(rows):
            ids[i, length - len(row):] = torch.tensor(row)
            mask[i, length - len(row):] = 1
        return ids.to(images.device), mask.to(images.device)

    def _embed(self, images: torch.Tensor, instructions: list[str], num_queries: int):
        """Everything before the language model, under no_grad: it depends on nothing learnable.

        :return: embeds (B, L + N, D) with placeholder rows for the queries, attention mask,
            3-D positions (3, B, L + N), image mask (B, L + N), DeepStack features.
        """
        B, V, H, W = images.shape[:4]
        if self.config.pretrained and H * W < MIN_PIXELS:
            raise ValueError(f'Qwen3-VL needs images of at least {MIN_PIXELS} pixels (256x256), '
                             f'got {H}x{W}: set image_size to 256 or more')
        ids, mask = self.token_ids(images, instructions, num_queries)
        pixel_values, grid = patchify(images.reshape(B * V, *images.shape[2:]))
        with torch.no_grad():
            vision = self.model.get_image_features(pixel_values.to(self.dtype), grid)
            embeds = self.model.get_input_embeddings()(ids)
            image_mask = ids == self.image_token_id
            # Image features in (sample, view) order fill the image pads in reading order.
            embeds = embeds.masked_scatter(image_mask[..., None],
                                           torch.cat(vision.pooler_output).to(embeds.dtype))
            deepstack = [torch.cat(f) for f in vision.deepstack_features]
            positions, _ = self.model.get_rope_index(
                ids, mm_token_type_ids=image_mask.int(), image_grid_thw=grid,
                attention_mask=mask)
        return embeds, mask, positions, image_mask, deepstack

    def encode_prompt(self, images: torch.Tensor, instructions: list[str],
                      num_queries: int) -> Prompt:
        embeds, mask, positions, image_mask, deepstack = self._embed(images, instructions,
                                                                     num_queries)
        L = embeds.shape[1] - num_queries
        cache = DynamicCache(config=self.model.config.text_config)
        with torch.no_grad():
            self.model.language_model(
                inputs_embeds=embeds[:, :L], attention_mask=mask[:, :L],
                position_ids=positions[:, :, :L], visual_pos_masks=image_mask[:, :L],
                deepstack_visual_embeds=deepstack, cache=cache, use_cache=True)
        return Prompt(cache=cache, attention_mask=mask, query_positions=positions[:, :, L:])

    def attend(self, prompt: Prompt, queries: torch.Tensor) -> torch.Tensor:
        # The call appends the query keys to the cache: a Prompt serves one attend.
        out = self.model.language_model(
            inputs_embeds=queries.to(self.dtype), attention_mask=prompt.attention_mask,
            position_ids=prompt.query_positions, cache=prompt.cache, use_cache=True)
        return out.last_hidden_state.float()

    def full_pass(self, images: torch.Tensor, instructions: list[str],
                  queries: torch.Tensor) -> torch.Tensor:
        N = queries.shape[1]
        embeds, mask, positions, image_mask, deepstack = self._embed(images, instructions, N)
        embeds = torch.cat([embeds[:, :-N], queries.to(embeds.dtype)], 1)
        out = self.model.language_model(
            inputs_embeds=embeds, attention_mask=mask, position_ids=positions,
            visual_pos_masks=image_mask, deepstack_visual_embeds=deepstack)
        return out.last_hidden_state[:, -N:].float()
