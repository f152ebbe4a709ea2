# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Both frozen backbones: shapes, frozenness, the exact KV-cache shortcut, Qwen's preprocessing."""
import numpy as np
import pytest
import torch

from remem_vla_ros.model.backbones import build_backbone
from remem_vla_ros.model.backbones.qwen3vl import patchify
from model_fakes import fake_batch, small_config


def make(name):
    c = small_config(name, image_size=64)
    return build_backbone(c.backbone, len(c.camera_names), c.image_size), c


def test_shapes_and_frozen(backbone_preset):
    backbone, c = make(backbone_preset)
    batch = fake_batch(c)
    queries = torch.randn(3, 5, backbone.width, requires_grad=True)
    out = backbone(batch['images'], batch['instructions'], queries)
    assert out.shape == (3, 5, backbone.width) and out.dtype == torch.float32
    assert not any(p.requires_grad for p in backbone.parameters())
    backbone.train()
    assert not backbone.training and not any(m.training for m in backbone.modules())


def test_prompt_cache_equals_the_full_pass(backbone_preset):
    backbone, c = make(backbone_preset)
    batch = fake_batch(c)
    queries = torch.randn(3, 6, backbone.width, requires_grad=True)
    full = backbone.full_pass(batch['images'], batch['instructions'], queries)
    cached = backbone.attend(backbone.encode_prompt(batch['images'], batch['instructions'], 6),
                             queries)
    weights = torch.randn_like(full)
    grad_full, = torch.autograd.grad((full * weights).sum(), queries)
    grad_cached, = torch.autograd.grad((cached * weights).sum(), queries)
    torch.testing.assert_close(cached, full, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(grad_cached, grad_full, rtol=1e-4, atol=1e-9)
    assert grad_full.abs().max() > 0


def test_instructions_of_different_lengths_do_not_change_each_other(backbone_preset):
    """Left padding: a sample's output does not depend on what else is in the batch."""
    backbone, c = make(backbone_preset)
    batch = fake_batch(c)
    queries = torch.randn(3, 4, backbone.width)
    together = backbone(batch['images'], batch['instructions'], queries)
    alone = backbone(batch['images'][1:2], batch['instructions'][1:2], queries[1:2])
    torch.testing.assert_close(together[1:2], alone, rtol=1e-4, atol=1e-5)


def test_too_long_instruction_is_a_clear_error():
    backbone, c = make('tiny')
    batch = fake_batch(c, B=1)
    with pytest.raises(ValueError, match='max_instruction_bytes'):
        backbone(batch['images'], ['x' * 500], torch.zeros(1, 2, backbone.width))


def qwen_image_processor():
    from transformers.models.qwen2_vl.image_processing_pil_qwen2_vl import (
        Qwen2VLImageProcessorPil)
    # Qwen3-VL-2B-Instruct's preprocessor_config.json values.
    return Qwen2VLImageProcessorPil(patch_size=16, merge_size=2, temporal_patch_size=2,
                                    image_mean=[0.5] * 3, image_std=[0.5] * 3,
                                    size={'longest_edge': 16777216, 'shortest_edge': 65536})


@pytest.mark.parametrize('size', [(256, 256), (256, 320)])
def test_patchify_equals_the_qwen_image_processor(size):
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 256, (*size, 3), dtype=np.uint8) for _ in range(2)]
    reference = qwen_image_processor()(images=images, return_tensors='pt')
    pixels, grid = patchify(torch.from_numpy(np.stack(images)))
    assert torch.equal(grid, reference['image_grid_thw'])
    assert torch.equal(pixels, reference['pixel_values'])


def test_qwen_token_ids_equal_the_tokenizer_on_the_processors_expansion():
    """What Qwen3VLProcessor does (expand each image pad to grid.prod() // 4), then tokenise."""
    c = small_config('tiny-qwen3vl', image_size=256)
    backbone = build_backbone(c.backbone, 2, 256)
    # 256x256: Qwen3-VL's processor does not resize it (its minimum area), as in deployment.
    images = torch.zeros(2, 2, 256, 256, 3, dtype=torch.uint8)
    instructions = ['pick up the red block', 'drücke den Knopf 3×']
    ids, mask = backbone.token_ids(images, instructions, num_queries=3)
    grid = qwen_image_processor()(images=[np.zeros((256, 256, 3), np.uint8)],
                                  return_tensors='pt')['image_grid_thw'][0]
    tokenizer = backbone.tokenizer
    pads = '<|image_pad|>' * int(grid.prod() // 4)
    for row, text in enumerate(instructions):
        prompt = ('<|im_start|>user\n' + f'<|vision_start|>{pads}<|vision_end|>' * 2 + text
                  + '<|im_end|>\n<|im_start|>assistant\n')
        expected = tokenizer(prompt, add_special_tokens=False)['input_ids']
        expected += [tokenizer.pad_token_id] * 3
        real = ids[row][mask[row].bool()].tolist()
        assert real == expected
        assert (ids[row] == backbone.image_token_id).sum() == 2 * grid.prod() // 4
    assert tokenizer.decode(ids[0][mask[0].bool()]).count('pick up the red block') == 1


def test_qwen_loads_a_local_pretrained_directory(tmp_path):
    """The from_pretrained path: a Qwen3VLForConditionalGeneration directory (as on the hub),
    loaded into Qwen3VLModel without its LM head, gives the same outputs as the source model."""
    from transformers import Qwen3VLForConditionalGeneration

    from remem_vla_ros.model.backbones.qwen3vl import Qwen3VLBackbone, random_config
    from remem_vla_ros.model.config import BackboneConfig

    source = Qwen3VLBackbone(BackboneConfig(kind='qwen3vl', width=64, random_shape='tiny'))
    full = Qwen3VLForConditionalGeneration(random_config('tiny', source.tokenizer))
    full.model.load_state_dict(source.model.state_dict())
    full.save_pretrained(tmp_path / 'qwen')
    source.tokenizer.save_pretrained(tmp_path / 'qwen')

    loaded = Qwen3VLBackbone(BackboneConfig(kind='qwen3vl', width=64,
                                            pretrained=str(tmp_path / 'qwen'), dtype='float32'))
    assert loaded.config.identity == f'qwen3vl:{tmp_path / "qwen"}'
    images = torch.randint(0, 256, (1, 2, 256, 256, 3), dtype=torch.uint8)
    queries = torch.randn(1, 4, 64)
    torch.testing.assert_close(loaded(images, ['pick'], queries),
                               source(images, ['pick'], queries), rtol=0, atol=0)
    with pytest.raises(ValueError, match='at least 65536 pixels'):
        loaded(images[:, :, :64, :64], ['pick'], queries)


def test_the_tiny_backbones_weight_fields_are_what_its_features_depend_on():
    """What the ablation compares before it reuses a pretrained backbone: the fields left out
    leave the seeded weights and the features as they are, and each one kept changes them, or
    (max_instruction_bytes) what its pretraining trains them with."""
    import dataclasses

    from remem_vla_ros.training.backbone_pretraining import _Objective
    from remem_vla_ros.training.pretrain_config import PretrainConfig
    c = small_config('tiny', image_size=64)
    batch = fake_batch(c)

    def function(config):
        backbone = build_backbone(config, len(c.camera_names), c.image_size)
        queries = torch.randn(3, 5, config.width, generator=torch.Generator().manual_seed(0))
        return backbone.state_dict(), backbone(batch['images'], batch['instructions'], queries)

    def same(a, b):
        (wa, fa), (wb, fb) = a, b
        return (wa.keys() == wb.keys() and fa.shape == fb.shape and torch.equal(fa, fb)
                and all(wa[k].shape == wb[k].shape and torch.equal(wa[k], wb[k]) for k in wa))
    base = c.backbone
    reference = function(base)
    for name, value in (('dtype', 'float32'), ('prompt_cache', not base.prompt_cache),
                        ('random_shape', '2b' if base.random_shape == 'tiny' else 'tiny')):
        assert name not in base.weight_fields()
        assert same(function(dataclasses.replace(base, **{name: value})), reference), name
    for name, value in (('width', 2 * base.width), ('layers', base.layers + 1),
                        ('vision_layers', base.vision_layers + 1), ('heads', 2 * base.heads),
                        ('patch_size', base.patch_size // 2), ('seed', base.seed + 1)):
        assert name in base.weight_fields()
        assert not same(function(dataclasses.replace(base, **{name: value})), reference), name
    # The instruction is left-padded to max_instruction_bytes and the padding masked, with
    # positions counted over the valid tokens: the seeded weights and features do not depend on
    # it (but for float rounding over a longer row, which some CPUs show and some do not). The
    # pretraining's text decoder reads that many bytes, so a pretrained backbone's weights do.
    longer = dataclasses.replace(base, max_instruction_bytes=base.max_instruction_bytes + 8)
    (weights, features), (weights_0, features_0) = function(longer), reference
    assert 'max_instruction_bytes' in base.weight_fields()
    assert all(torch.equal(weights[k], weights_0[k]) for k in weights_0)
    torch.testing.assert_close(features, features_0, rtol=0, atol=1e-5)
    views = len(c.camera_names)
    decoders = [_Objective(base.width, views, PretrainConfig(), config.max_instruction_bytes)
                for config in (base, longer)]
    assert decoders[0].text.weight.shape != decoders[1].text.weight.shape
