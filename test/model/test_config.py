# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Config dataclasses: presets, validation messages, dict round-trips. No torch needed."""
import subprocess
import sys

import pytest

from remem_vla_ros.model.config import ConfigError, PolicyConfig, preset, PRESETS


def test_the_paper_preset_has_the_papers_numbers():
    c = preset('qwen3vl-2b')
    assert (c.memory.frame_beta, c.memory.chunk_beta) == (0.5, 0.5)
    assert (c.memory.num_frame, c.memory.num_chunk) == (64, 64)
    assert c.action_head.chunk_size == 30 and c.memory.chunk_interval == 30
    assert c.connector.layers == 12 and c.action_head.sample_steps == 20
    assert c.image_head.loss_weight == 0.5 and c.image_size == 256
    assert c.camera_names == ('wrist', 'third_person') and c.action_dim == 7
    assert c.backbone.kind == 'qwen3vl' and c.backbone.pretrained == 'Qwen/Qwen3-VL-2B-Instruct'


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_presets_round_trip_through_dicts(name):
    c = preset(name)
    assert PolicyConfig.from_dict(c.to_dict()) == c
    assert PolicyConfig.from_dict(c.to_dict()).hash() == c.hash()


def test_a_typo_in_a_preset_name_suggests_the_closest():
    with pytest.raises(ConfigError, match="did you mean 'tiny'"):
        preset('tinny')


def test_unknown_and_invalid_keys_name_the_field():
    with pytest.raises(ConfigError, match="'memory.levelz'.*did you mean 'levels'"):
        preset('tiny').replace(**{'memory.levelz': 'dual'})
    with pytest.raises(ConfigError, match='memory.levels must be one of'):
        preset('tiny').replace(**{'memory.levels': 'both'})
    with pytest.raises(ConfigError, match='image_head.camera'):
        preset('tiny').replace(**{'image_head.camera': 'left'})
    with pytest.raises(ConfigError, match='multiple of 32'):
        preset('tiny').replace(image_size=48)


def test_levels_keep_the_total_number_of_memory_queries():
    for levels in ('none', 'frame', 'chunk', 'dual'):
        m = preset('tiny').replace(**{'memory.levels': levels}).memory
        assert m.num_frame + m.num_chunk == 32


def test_config_module_imports_without_torch():
    code = ('import sys; import remem_vla_ros.model.config as c; c.preset("qwen3vl-2b"); '
            'assert "torch" not in sys.modules, "config imported torch"')
    subprocess.run([sys.executable, '-c', code], check=True)


def test_only_the_relative_frame_shifts_the_joints_by_the_state():
    absolute = preset('tiny').replace(use_state=True)
    relative = absolute.replace(action_frame='relative')
    assert absolute.shifted_joints == 0
    assert relative.shifted_joints == relative.relative_joints == relative.action_dim - 1 == 6
