# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Self-supervised pretraining of the tiny backbone: it makes the query outputs see the images,
its weights load frozen into a policy, a checkpoint trained on it loads without the directory,
and bad inputs are clear errors that write nothing."""
import json
import shutil
from dataclasses import replace

import pytest
import torch
from fake_dataset import write_dataset

from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.model.checkpoint import CheckpointInfo, load_checkpoint, save_checkpoint
from remem_vla_ros.model.config import preset
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.training import backbone_pretraining
from remem_vla_ros.training.backbone_pretraining import carry_scale, plateau_image_loss, pretrain
from remem_vla_ros.training.pretrain_config import PretrainConfig, PretrainError

# A few hundred small steps: the image loss needs them before the outputs follow the frames.
RECIPE = PretrainConfig(steps=300, batch_size=8, lr=3e-3, frames=64, readouts=4,
                        decoded_readouts=2)
SHORT_TEXT = {'backbone.max_instruction_bytes': 32}     # 'follow the bar'; a shorter sequence


@pytest.fixture(scope='module')
def pretrained(tmp_path_factory):
    root = tmp_path_factory.mktemp('pre')
    dataset = write_dataset(root / 'ds', lengths=(12, 9, 15, 10), size=32)
    record = pretrain(dataset, root / 'backbone', preset('tiny').replace(**SHORT_TEXT), RECIPE)
    return root / 'backbone', record


def test_pretraining_makes_the_query_outputs_depend_on_the_frame(pretrained):
    path, record = pretrained
    sensitivity = record['image_sensitivity']
    # The outputs follow the frames several times more than the seeded init's do (on the
    # simulated frames it is 100x: BENCHMARKS.md; the fake's white bar is easier to see).
    assert sensitivity['pretrained'] > 3 * sensitivity['seeded_init']
    assert sensitivity['pretrained'] > 0.05
    first, last = record['losses'][0], record['final_loss']
    assert last['image'] < first['image'] and last['carry'] < 0.5 * first['carry']
    assert json.loads((path / 'pretrain.json').read_text())['recipe']['steps'] == 300
    assert record['seeds_given_up'] == [] and record['recipe']['seed'] == 0


def test_a_policy_loads_the_pretrained_backbone_frozen_and_its_checkpoint_needs_no_directory(
        pretrained, tmp_path):
    path, _ = pretrained
    copy = tmp_path / 'backbone-copy'
    shutil.copytree(path, copy)
    config = preset('tiny').replace(**{'backbone.pretrained': str(copy)})
    seeded = ReMemVLA(preset('tiny'))
    policy = ReMemVLA(config)
    name = 'backbone.layers.0.qkv.weight'
    assert not torch.equal(policy.state_dict()[name], seeded.state_dict()[name])
    assert all(not p.requires_grad for p in policy.backbone.parameters())
    trainable = {id(p) for p in policy.trainable_parameters()}
    assert all(id(p) not in trainable for p in policy.backbone.parameters())
    assert config.backbone.identity == 'tiny:pretrained:backbone-copy'
    save_checkpoint(policy, tmp_path / 'ckpt', CheckpointInfo(config))
    # The checkpoint holds the backbone's weights: it loads where the directory is gone.
    shutil.rmtree(copy)
    loaded, _ = load_checkpoint(tmp_path / 'ckpt')
    assert torch.equal(loaded.state_dict()[name], policy.state_dict()[name])
    with pytest.raises(FileNotFoundError, match='pretrain-backbone'):
        ReMemVLA(config)
    # A checkpoint directory also serves as backbone.pretrained: its frozen backbone, reused.
    reused = ReMemVLA(preset('tiny').replace(**{'backbone.pretrained': str(tmp_path / 'ckpt')}))
    backbone = {k: v for k, v in policy.state_dict().items() if k.startswith('backbone.')}
    assert backbone and all(torch.equal(reused.state_dict()[k], v) for k, v in backbone.items())
    assert not torch.equal(reused.state_dict()['action_queries'],
                           policy.state_dict()['action_queries'])    # only the backbone
    with pytest.raises(ValueError, match='does not fit this backbone config'):
        ReMemVLA(preset('tiny').replace(**{'backbone.pretrained': str(tmp_path / 'ckpt'),
                                           'backbone.width': 32, 'memory.width': 32}))


def test_weights_of_another_shape_are_refused(pretrained):
    path, _ = pretrained
    wider = preset('tiny').replace(**{'backbone.pretrained': str(path), 'backbone.width': 32,
                                      'memory.width': 32})
    with pytest.raises(ValueError, match='does not fit this backbone config'):
        ReMemVLA(wider)


def test_the_bank_spreads_its_frames_or_draws_a_share_from_the_openings(tmp_path):
    dataset = LeRobotDataset(write_dataset(tmp_path / 'ds', lengths=(12, 9, 15, 10), size=32))
    cameras = preset('tiny').camera_names
    spread = backbone_pretraining.load_frames(dataset, cameras, 32, 23)
    # Every second frame of the 46, across episode boundaries.
    assert len(spread) == 23 and sorted(set(spread.episodes)) == [0, 1, 2, 3]
    assert (spread.indices[spread.episodes == 1] == [0, 2, 4, 6, 8]).all()
    assert (spread.indices[spread.episodes == 2] == [1, 3, 5, 7, 9, 11, 13]).all()
    # Half of 24 from the first 3 frames of each episode (12 frames, each once), the other 12
    # spread as a bank of 12 would be (every third frame: the stride rounds down, 16 frames).
    opened = backbone_pretraining.load_frames(dataset, cameras, 32, 24, opening_frames=3,
                                              opening_share=0.5)
    rest = backbone_pretraining.load_frames(dataset, cameras, 32, 12)
    openings = [(e, i) for e in range(4) for i in range(3)]

    def frames(bank):
        return sorted(zip(bank.episodes.tolist(), bank.indices.tolist()))
    assert frames(opened) == sorted(frames(rest) + openings)
    # A frame drawn by both is in the bank twice, its images the same.
    first = [k for k, f in enumerate(zip(opened.episodes, opened.indices)) if f == (2, 0)]
    assert len(first) == 2 and torch.equal(opened.images[first[0]], opened.images[first[1]])
    for bad in ({'opening_frames': 3}, {'opening_share': 0.5}, {'opening_frames': -1},
                {'opening_frames': 3, 'opening_share': 1.0}):
        with pytest.raises(PretrainError, match='opening'):
            PretrainConfig(**bad)


def test_bad_inputs_are_clear_errors_that_write_nothing(pretrained, tmp_path, capsys):
    path, _ = pretrained
    weights = (path / 'backbone.safetensors').read_bytes()
    # An existing output is never overwritten.
    with pytest.raises(PretrainError, match='already holds a pretrained backbone'):
        pretrain(tmp_path, path, preset('tiny'), RECIPE)
    assert (path / 'backbone.safetensors').read_bytes() == weights
    # Only the tiny backbone is pretrained here.
    with pytest.raises(PretrainError, match='only the tiny backbone'):
        pretrain(tmp_path, tmp_path / 'q', preset('tiny-qwen3vl'), RECIPE)
    # A dataset without the policy's cameras.
    one_camera = write_dataset(tmp_path / 'one', lengths=(5, 5), cameras=('wrist',))
    with pytest.raises(PretrainError, match='missing'):
        pretrain(one_camera, tmp_path / 'b', preset('tiny'), RECIPE)
    assert not (tmp_path / 'b').exists()
    with pytest.raises(PretrainError, match='decoded_readouts'):
        PretrainConfig(readouts=2, decoded_readouts=4)
    # The CLI says what is wrong and exits 1.
    assert main(['pretrain-backbone', '--dataset', str(tmp_path / 'one'), '--out',
                 str(tmp_path / 'c'), '--steps', '0', '--no-progress']) == 1
    assert 'steps must be >= 1' in capsys.readouterr().err
    assert main(['pretrain-backbone', '--dataset', str(tmp_path / 'one'), '--out',
                 str(tmp_path / 'c'), '--plateau-loss', '0', '--no-progress']) == 1
    assert 'plateau_loss must be > 0' in capsys.readouterr().err
    assert main(['pretrain-backbone', '--dataset', str(tmp_path / 'one'), '--out',
                 str(tmp_path / 'c'), '--opening-frames', '40', '--no-progress']) == 1
    assert 'give both or neither' in capsys.readouterr().err
    assert main(['pretrain-backbone', '--dataset', str(tmp_path / 'one'), '--out',
                 str(tmp_path / 'c'), '--carry-ramp', '1', '--no-progress']) == 1
    assert 'carry_ramp must be in [0, 1)' in capsys.readouterr().err
    assert main(['pretrain-backbone', '--dataset', str(tmp_path / 'one'), '--out',
                 str(tmp_path / 'c'), '--carry-steps', '0', '--no-progress']) == 1
    assert 'carry_steps must be >= 1' in capsys.readouterr().err
    for beta in ('0', '1.5'):
        assert main(['pretrain-backbone', '--dataset', str(tmp_path / 'one'), '--out',
                     str(tmp_path / 'c'), '--carry-beta', beta, '--no-progress']) == 1
        assert 'carry_beta must be in (0, 1]' in capsys.readouterr().err
    assert not (tmp_path / 'c').exists()


def test_the_carried_vectors_fade_in_over_the_first_third_of_the_steps(tmp_path, monkeypatch):
    config = PretrainConfig(steps=30)
    assert [carry_scale(s, config) for s in (0, 5, 10, 29)] == [0.0, 0.5, 1.0, 1.0]
    assert carry_scale(0, replace(config, carry_ramp=0.0)) == 1.0
    # What the backbone is fed at the readouts: the learnt vectors alone at step 0 (their init
    # norm is 0.02 sqrt(D)), the carried vectors on top at full scale by the end.
    fed = []
    original = backbone_pretraining.TinyBackbone.trainable_pass

    def recording(self, images, instructions, queries):
        fed.append(float(queries.detach().norm(dim=-1).mean()))
        return original(self, images, instructions, queries)
    monkeypatch.setattr(backbone_pretraining.TinyBackbone, 'trainable_pass', recording)
    dataset = write_dataset(tmp_path / 'ds', lengths=(6, 5), size=32)
    unchecked = replace(SHORT, plateau_step=SHORT.steps)     # a run this short is not checked
    pretrain(dataset, tmp_path / 'b', preset('tiny').replace(**SHORT_TEXT), unchecked)
    width = preset('tiny').backbone.width
    assert len(fed) == SHORT.steps
    assert fed[0] < 0.05 * width ** 0.5 < 0.2 * width ** 0.5 < fed[-1]


def test_carry_steps_feed_each_later_pass_the_memory_update_on_a_fresh_frame(tmp_path,
                                                                            monkeypatch):
    """With carry_steps 2 each sample takes two passes, as two memory writes follow each
    other: the second on other frames, fed b x the first's output + (1 - b) x what it was fed."""
    calls = []
    original = backbone_pretraining.TinyBackbone.trainable_pass

    def recording(self, images, instructions, queries):
        out = original(self, images, instructions, queries)
        calls.append((images.clone(), queries.detach().clone(), out.detach().clone()))
        return out
    monkeypatch.setattr(backbone_pretraining.TinyBackbone, 'trainable_pass', recording)
    dataset = write_dataset(tmp_path / 'ds', lengths=(6, 5, 7), size=32)
    config = replace(SHORT, steps=12, plateau_step=12, carry_steps=2, carry_beta=0.3)
    record = pretrain(dataset, tmp_path / 'b', preset('tiny').replace(**SHORT_TEXT), config)
    assert record['recipe']['carry_steps'] == 2 and record['recipe']['carry_beta'] == 0.3
    assert len(calls) == 2 * config.steps
    for (_, fed, out), (_, later_fed, _) in zip(calls[::2], calls[1::2]):
        assert torch.allclose(later_fed, 0.3 * out + 0.7 * fed, atol=1e-6)
    assert any(not torch.equal(a[0], b[0]) for a, b in zip(calls[::2], calls[1::2]))
    assert all(row['carry'] > 0 for row in record['losses'])


def test_the_text_objective_makes_the_action_rows_show_the_instruction(tmp_path, capsys):
    """Two instructions over the same frames: with the text objective the readouts where the
    action queries sit tell them apart; with text_weight 0 they barely do (sequential's six
    orders 0.02-0.11 %: BENCHMARKS.md, thirty-fourth attempt)."""
    tasks = ('press red, then blue', 'press blue, then red')
    dataset = write_dataset(tmp_path / 'ds', lengths=(8, 8, 8, 8), size=32, tasks=tasks)
    config = preset('tiny').replace(**SHORT_TEXT)
    recipe = replace(RECIPE, plateau_step=RECIPE.steps)      # too short to be checked
    apart = {}
    for weight in (1.0, 0.0):
        out = tmp_path / f'text-{weight:g}'
        record = pretrain(dataset, out, config, replace(recipe, text_weight=weight))
        losses = record['losses']
        if weight:     # about 0.5 nats a byte where it knows the bytes both share, not which
            assert losses[-1]['text'] < 0.1
        else:
            assert 'text' not in losses[-1]
        backbone = backbone_pretraining.TinyBackbone(
            replace(config.backbone, pretrained=str(out)), 2, config.image_size)
        bank = backbone_pretraining.load_frames(LeRobotDataset(dataset), config.camera_names,
                                                config.image_size, 1)
        views = bank.images.expand(2, -1, -1, -1, -1)       # one frame, under both instructions
        with torch.no_grad():
            rows = backbone.full_pass(views, list(tasks),
                                      torch.zeros(2, recipe.readouts, backbone.width))
        rows = rows[:, :recipe.decoded_readouts]
        apart[weight] = float((rows[0] - rows[1]).norm(dim=-1).mean() / rows.norm(dim=-1).mean())
    assert apart[1.0] > 0.1 and apart[1.0] > 5 * apart[0.0], apart
    # A negative weight is a clear error that writes nothing.
    assert main(['pretrain-backbone', '--dataset', str(dataset), '--out', str(tmp_path / 'c'),
                 '--text-weight', '-1', '--no-progress']) == 1
    assert 'text_weight must be >= 0' in capsys.readouterr().err
    assert not (tmp_path / 'c').exists()


def test_model_options_reshape_the_pretrained_backbone(tmp_path, capsys):
    """--model-option backbone.patch_size=8: the weights are for that shape (a policy with the
    same option loads them, the preset's patch 16 is refused); a typo is a clear error."""
    dataset = write_dataset(tmp_path / 'ds', lengths=(6, 5), size=32)
    assert main(['pretrain-backbone', '--dataset', str(dataset), '--out', str(tmp_path / 'b'),
                 '--model-option', 'backbone.patch_size=8', '--model-option',
                 'backbone.max_instruction_bytes=32', '--steps', '2', '--batch-size', '2',
                 '--frames', '8', '--no-progress']) == 0
    record = json.loads((tmp_path / 'b' / 'pretrain.json').read_text())
    assert record['backbone']['patch_size'] == 8
    shaped = {**SHORT_TEXT, 'backbone.pretrained': str(tmp_path / 'b')}
    ReMemVLA(preset('tiny').replace(**shaped, **{'backbone.patch_size': 8}))
    with pytest.raises(ValueError, match='does not fit this backbone config'):
        ReMemVLA(preset('tiny').replace(**shaped))
    assert main(['pretrain-backbone', '--dataset', str(dataset), '--out', str(tmp_path / 'c'),
                 '--model-option', 'backbone.patch=8', '--no-progress']) == 1
    assert "unknown config key 'backbone.patch'" in capsys.readouterr().err
    assert not (tmp_path / 'c').exists()


# Logged image losses (steps 300-500, from their pretrain.json) of 128-wide pretrainings on the
# simulated frames (BENCHMARKS.md, thirty-first attempt): 3,000 steps on spatial frames, seed 0,
# whose backbone came out blind (the policy on it 0 of 60, never picking the block); 600 steps on
# the same frames with seed 1, which learnt; 3,000 steps on spatial and visual frames, seed 0.
STUCK_SPATIAL_SEED0 = [1.072, 1.131, 0.979, 1.071, 1.001]
LEARNING_SPATIAL_SEED1 = [0.647, 0.557, 0.514, 0.5, 0.525]
LEARNING_JOINT_SEED0 = [0.589, 0.507, 0.518, 0.447, 0.387]


def test_the_plateau_window_tells_a_blind_run_from_a_learning_one():
    config = PretrainConfig()

    def logged(images):
        return ([{'step': s, 'image': 1.1, 'carry': 1.0} for s in (0, 50, 100, 150, 200, 250)]
                + [{'step': 300 + 50 * i, 'image': v, 'carry': 0.1}
                   for i, v in enumerate(images)])
    assert plateau_image_loss(logged(STUCK_SPATIAL_SEED0), config) >= config.plateau_loss
    assert plateau_image_loss(logged(LEARNING_SPATIAL_SEED1), config) < config.plateau_loss
    assert plateau_image_loss(logged(LEARNING_JOINT_SEED0), config) < config.plateau_loss
    with pytest.raises(PretrainError, match='plateau_step'):
        PretrainConfig(plateau_step=0)


SHORT = PretrainConfig(steps=30, batch_size=4, frames=32, readouts=4, decoded_readouts=2,
                       plateau_step=10, restarts=1)


def test_a_seed_stuck_at_the_mean_frame_is_given_up_for_the_next(tmp_path, monkeypatch):
    dataset = write_dataset(tmp_path / 'ds', lengths=(6, 5), size=32)
    calls = []

    def first_stuck(losses, config):
        calls.append(config.seed)
        return 1.0 if len(calls) == 1 else 0.1
    monkeypatch.setattr(backbone_pretraining, 'plateau_image_loss', first_stuck)
    record = pretrain(dataset, tmp_path / 'b', preset('tiny').replace(**SHORT_TEXT), SHORT)
    assert calls == [0, 1]
    assert record['seeds_given_up'] == [{'seed': 0, 'plateau_image_loss': 1.0}]
    assert record['recipe']['seed'] == 1 and record['final_loss']['step'] == 29
    assert (tmp_path / 'b' / 'backbone.safetensors').is_file()


def test_when_every_seed_stays_at_the_mean_frame_it_is_a_clear_error_that_writes_nothing(
        tmp_path, caplog):
    dataset = write_dataset(tmp_path / 'ds', lengths=(6, 5), size=32)
    never = replace(SHORT, plateau_loss=1e-9)       # any loss counts as the mean frame's
    with pytest.raises(PretrainError, match=r'stayed at the mean frame .* seeds \[0, 1\]'):
        pretrain(dataset, tmp_path / 'b', preset('tiny').replace(**SHORT_TEXT), never)
    assert not (tmp_path / 'b').exists()
    assert 'seed 0: the image loss is still' in caplog.text
    assert 'starting over with the next seed' in caplog.text
