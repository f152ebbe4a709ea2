# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The trainer: loss falls, resets give fresh memory, exact resume, clear errors before step 1."""
import json
import logging
import os
import shutil

import pytest
import torch
from safetensors.torch import load_file, save_file

from remem_vla_ros.cli.train import main as train_main
from remem_vla_ros.model.backbones.tiny import PRETRAINED_WEIGHTS
from remem_vla_ros.model.checkpoint import load_checkpoint
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.training.config import TrainConfigError, load_train_config
from remem_vla_ros.training.schedule import lr_factor
from remem_vla_ros.training.trainer import Trainer, TrainError
from fake_dataset import write_dataset

SMALL_MODEL = ['model.image_size=32', 'model.action_head.chunk_size=4',
               'model.memory.chunk_interval=3', 'model.memory.num_queries=8',
               'model.queries.num_action=4', 'model.queries.num_hindsight=4',
               'model.action_head.sample_steps=4', 'model.image_head.image_size=16']


@pytest.fixture(scope='module')
def dataset(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp('ds'))


def config(dataset, out, *extra):
    return load_train_config('config/train/tiny.yaml', [
        f'dataset={dataset}', f'out={out}', 'batch_size=3', 'steps=4', 'warmup_steps=0',
        'progress=false', 'prefetch_workers=1', 'device=cpu', *SMALL_MODEL, *extra])


def test_overrides_parse_and_typos_suggest():
    c = load_train_config('config/train/tiny.yaml', ['steps=7', 'lr=1e-3', 'resume=true',
                                                     'model.memory.levels=frame'])
    assert (c.steps, c.lr, c.resume) == (7, 1e-3, True)
    assert c.policy_config().memory.levels == 'frame'
    with pytest.raises(TrainConfigError, match="did you mean 'steps'"):
        load_train_config('config/train/tiny.yaml', ['stepz=3'])
    with pytest.raises(TrainConfigError, match='memory.levels must be one of'):
        load_train_config('config/train/tiny.yaml', ['model.memory.levels=all'])
    with pytest.raises(TrainConfigError, match='keyframe_weight must be >= 1'):
        load_train_config('config/train/tiny.yaml', ['keyframe_weight=0.5'])
    with pytest.raises(TrainConfigError, match='keyframe_follow must be >= 0 frames, got -2'):
        load_train_config('config/train/tiny.yaml', ['keyframe_follow=-2'])
    for bad in ('2', 'nan', '-0.1'):
        with pytest.raises(TrainConfigError, match='policy_action_weight must be in \\[0, 1\\]'):
            load_train_config('config/train/tiny.yaml', [f'policy_action_weight={bad}'])
    with pytest.raises(TrainConfigError, match='need start_slots >= 0'):
        load_train_config('config/train/tiny.yaml', ['start_slots=-1'])


def test_the_loss_falls(dataset, tmp_path):
    trainer = Trainer(config(dataset, tmp_path / 'run', 'steps=60', 'lr=2e-3', 'log_every=5',
                             'checkpoint_every=1000'))
    trainer.fit()
    rows = [json.loads(line) for line in (tmp_path / 'run/metrics.jsonl').read_text().splitlines()]
    losses = [r['loss'] for r in rows if 'loss' in r]
    assert sum(losses[-3:]) / 3 < 0.7 * sum(losses[:3]) / 3, losses
    assert {'data_wait_s', 'compute_s', 'frames_per_s', 'grad_norm', 'lr'} <= set(rows[0])
    assert (tmp_path / 'run/curves.png').stat().st_size > 0
    policy, info = load_checkpoint(tmp_path / 'run')      # out/ is a loadable checkpoint
    assert info.fps == 10.0 and info.joint_names[0] == 'shoulder_pan_joint'


def test_a_state_joint_the_data_holds_still_is_named_in_the_log(tmp_path, caplog):
    import logging
    caplog.set_level(logging.INFO, logger='remem_vla_ros.training.trainer')
    held = write_dataset(tmp_path / 'ds', still_joint=4)
    Trainer(config(held, tmp_path / 'run', 'model.use_state=true'))
    assert [r.getMessage() for r in caplog.records if 'fed as constants' in r.getMessage()] \
        == ['state dimensions the data holds within +-0.001, fed as constants: wrist_2_joint']


def test_a_relative_frame_run_saves_the_per_step_chunk_range(dataset, tmp_path, caplog):
    """action_frame=relative: the checkpoint's action stats are the range of every episode's
    chunks minus their start state, per chunk step (computed here independently). No state
    dimension of this data is held still, so the log names none."""
    import logging

    import numpy as np

    from remem_vla_ros.data.dataset import LeRobotDataset
    caplog.set_level(logging.INFO, logger='remem_vla_ros.training.trainer')
    trainer = Trainer(config(dataset, tmp_path / 'run', 'model.use_state=true',
                             'model.action_frame=relative'))
    assert not [r for r in caplog.records if 'fed as constants' in r.getMessage()]
    data = LeRobotDataset(dataset)
    trainer.fit()
    policy, _ = load_checkpoint(tmp_path / 'run')
    chunks = []
    for e in range(data.num_episodes):
        state, action = data.read_state_action(e)
        for t in range(len(action)):
            rows = action[np.minimum(np.arange(t, t + 4), len(action) - 1)].astype(float)
            rows[:, :6] -= state[t, :6]
            chunks.append(rows)
    np.testing.assert_allclose(policy.action_normalizer.low.numpy(), np.min(chunks, 0),
                               atol=1e-6)
    np.testing.assert_allclose(policy.action_normalizer.high.numpy(), np.max(chunks, 0),
                               atol=1e-6)
    assert np.all(np.max(chunks, 0)[0, :6] < np.max(chunks, 0)[3, :6])   # step 0 moves least


def record_compute_loss(trainer) -> list:
    """The (batch, memory) of every later ``compute_loss`` call, as the model got them."""
    seen = []
    original = trainer.policy.compute_loss

    def spy(batch, memory):
        seen.append((batch, memory))
        return original(batch, memory)

    trainer.policy.compute_loss = spy
    return seen


def test_a_reset_slot_starts_from_a_fresh_memory(dataset, tmp_path):
    trainer = Trainer(config(dataset, tmp_path / 'run'))
    fresh = trainer.policy.initial_memory(1)
    seen = record_compute_loss(trainer)
    resets = []
    for _ in range(16):
        trainer.train_step()
        resets.append(trainer.last_batch['reset'].copy())
    for (_, memory), reset in zip(seen, resets):
        for slot in range(3):
            is_fresh = all(torch.equal(getattr(memory, f)[slot], getattr(fresh, f)[0])
                           for f in ('frame', 'chunk', 'chunk_capture'))
            assert bool(memory.step[slot] == 0) == bool(reset[slot])
            if reset[slot]:
                assert is_fresh
    assert sum(r.sum() for r in resets) > 3    # several episode boundaries were crossed


def weights(path):
    return load_file(str(path / 'model.safetensors'))


@pytest.mark.parametrize('extra', [(), ('start_slots=2', 'keyframe_weight=3'),
                                   ('image_noise=3',), ('replay_frames=7', 'image_noise=3')],
                         ids=['plain', 'start-slots', 'image-noise', 'replay'])
def test_resume_is_exact(dataset, tmp_path, extra):
    Trainer(config(dataset, tmp_path / 'straight', 'checkpoint_every=100', *extra)).fit()
    first = Trainer(config(dataset, tmp_path / 'resumed', *extra))
    first.train_step()
    first.train_step()
    first.save()                                  # as if killed right after step 2
    first.stream.close()
    Trainer(config(dataset, tmp_path / 'resumed', 'resume=true', *extra)).fit()
    a, b = weights(tmp_path / 'straight'), weights(tmp_path / 'resumed')
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    # Resuming with another model config is refused before any step.
    with pytest.raises(TrainError, match='model config differs'):
        Trainer(config(dataset, tmp_path / 'resumed', 'resume=true',
                       'model.memory.frame_beta=0.9'))


def test_resume_with_more_steps_runs_the_new_schedule_and_fewer_are_refused(dataset, tmp_path,
                                                                          caplog):
    run = tmp_path / 'run'
    Trainer(config(dataset, run, 'checkpoint_every=2', 'lr=1e-3', 'lr_min=1e-5')).fit()
    # Longer, at another peak rate: the rate from step 4 on is the new schedule's, not the
    # saved one's (the scheduler's state holds the first run's lr as its base).
    with caplog.at_level(logging.INFO, logger='remem_vla_ros.training.trainer'):
        longer = Trainer(config(dataset, run, 'resume=true', 'steps=8', 'lr=2e-3',
                                'lr_min=1e-5', 'log_every=1'))
    assert longer.step == 4
    rate = [2e-3 * lr_factor(s, 8, 0, 2e-3, 1e-5) for s in range(9)]
    assert longer.optimizer.param_groups[0]['lr'] == pytest.approx(rate[4])
    assert 'steps 4 -> 8, lr 0.001 -> 0.002' in caplog.text
    longer.fit()
    rows = [json.loads(line) for line in (run / 'metrics.jsonl').read_text().splitlines()]
    # Each row logs the rate of the step after it.
    assert [r['lr'] for r in rows if r['step'] > 4] == pytest.approx(rate[5:])
    # Resuming the step-8 run with steps=6 asks to train backwards: refused, nothing written.
    before = sorted(p.name for p in (run / 'checkpoints').iterdir())
    with pytest.raises(TrainError, match='at step 8, past steps=6: give steps > 8'):
        Trainer(config(dataset, run, 'resume=true', 'steps=6'))
    assert sorted(p.name for p in (run / 'checkpoints').iterdir()) == before


def test_init_starts_a_new_run_from_a_checkpoints_weights(dataset, tmp_path):
    # The base run's tiny backbone is a pretrained one (here: the seeded weights, scaled),
    # whose directory is gone by the fine-tune: the checkpoint brings those weights.
    pretrained = tmp_path / 'pretrained'
    pretrained.mkdir()
    seeded = ReMemVLA(config(dataset, tmp_path / 'x').policy_config()).backbone.state_dict()
    save_file({k: v * 1.1 for k, v in seeded.items()}, str(pretrained / PRETRAINED_WEIGHTS))
    backbone = f'model.backbone.pretrained={pretrained}'
    Trainer(config(dataset, tmp_path / 'base', 'checkpoint_every=100', backbone)).fit()
    shutil.rmtree(pretrained)
    base = weights(tmp_path / 'base')
    assert torch.equal(base['backbone.norm.weight'], seeded['norm.weight'] * 1.1)
    tuned = Trainer(config(dataset, tmp_path / 'tuned', f'init={tmp_path / "base"}',
                           'seed=5', backbone))
    # Before any step the model is the checkpoint's, not the seed's fresh initialisation.
    now = {k: v.detach() for k, v in tuned.policy.state_dict().items()}
    for key in base:
        assert torch.equal(base[key], now[key]), key
    assert tuned.step == 0 and tuned.scheduler.last_epoch == 0    # a new schedule
    tuned.fit()
    after = weights(tmp_path / 'tuned')
    assert any(not torch.equal(base[k], after[k]) for k in base)  # and it trains on
    # Another model config, or init together with resume, is refused before any step.
    with pytest.raises(TrainError, match='cannot init from .*model config differs'):
        Trainer(config(dataset, tmp_path / 'other', f'init={tmp_path / "base"}', backbone,
                       'model.memory.frame_beta=0.9'))
    with pytest.raises(TrainError, match='cannot init from'):
        Trainer(config(dataset, tmp_path / 'none', f'init={tmp_path / "missing"}'))
    with pytest.raises(TrainConfigError, match='give one or the other'):
        config(dataset, tmp_path / 'both', f'init={tmp_path / "base"}', 'resume=true')
    assert not (tmp_path / 'other' / 'metrics.jsonl').exists()


def test_init_from_a_qwen3vl_run_reads_its_backbone_from_the_pretrained_directory(
        dataset, tmp_path):
    # A pretrained Qwen3-VL stays in backbone.pretrained: its checkpoints leave the backbone
    # out (gigabytes, frozen), so init must read it from there, not call it missing. Here a
    # tiny random Qwen3-VL written as a Hugging Face directory stands in for Qwen3-VL-2B.
    from remem_vla_ros.model.backbones.qwen3vl import Qwen3VLBackbone
    from remem_vla_ros.model.config import preset
    stand_in = Qwen3VLBackbone(preset('tiny-qwen3vl').backbone)
    pretrained = tmp_path / 'qwen'
    stand_in.model.save_pretrained(pretrained)
    stand_in.tokenizer.save_pretrained(pretrained)
    # Pretrained Qwen3-VL refuses images under 256x256, as its processor would upscale them.
    qwen = ['model_preset=tiny-qwen3vl', f'model.backbone.pretrained={pretrained}',
            'model.image_size=256', 'steps=1']
    Trainer(config(dataset, tmp_path / 'base', *qwen)).fit()
    stored = load_file(str(tmp_path / 'base' / 'model.safetensors'))
    assert stored and not any(k.startswith('backbone.') for k in stored)
    tuned = Trainer(config(dataset, tmp_path / 'tuned', f'init={tmp_path / "base"}', *qwen))
    now = tuned.policy.state_dict()
    for key, value in stored.items():
        assert torch.equal(value, now[key]), key
    backbone = {k: v for k, v in now.items() if k.startswith('backbone.')}
    assert backbone
    for key, value in stand_in.state_dict().items():
        assert torch.equal(value, backbone[f'backbone.{key}']), key


def test_bad_inputs_fail_before_the_first_step(dataset, tmp_path):
    with pytest.raises(TrainError, match='cameras'):
        Trainer(config(dataset, tmp_path / 'a', "model.camera_names=['wrist', 'left']",
                       "model.image_head.camera=wrist"))
    with pytest.raises(TrainError, match='action has 7 dimensions, the model expects 8'):
        Trainer(config(dataset, tmp_path / 'b', 'model.action_dim=8'))
    missing = write_dataset(tmp_path / 'no_action', drop_feature='action')
    with pytest.raises(TrainError, match="'action' is missing"):
        Trainer(config(missing, tmp_path / 'c'))
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(TrainError, match='not a LeRobot dataset'):
        Trainer(config(empty, tmp_path / 'd'))
    blocker = tmp_path / 'file'
    blocker.write_text('')
    with pytest.raises(TrainError, match='not writable'):
        Trainer(config(dataset, blocker / 'out'))
    with pytest.raises(TrainError, match='fewer than the 3 slots'):
        Trainer(config(dataset, tmp_path / 'e', 'val_episodes=4'))
    assert not any((tmp_path / n).exists() for n in ('a', 'b', 'c', 'd', 'e')
                   if (tmp_path / n / 'metrics.jsonl').exists())


def test_validation_and_the_cli(dataset, tmp_path, capsys):
    code = train_main(['--config', 'config/train/tiny.yaml', f'dataset={dataset}',
                       f'out={tmp_path / "run"}', 'batch_size=3', 'steps=3', 'val_episodes=1',
                       'val_every=3', 'val_max_frames=4', 'progress=false', 'device=cpu',
                       *SMALL_MODEL])
    assert code == 0
    rows = [json.loads(x) for x in (tmp_path / 'run/metrics.jsonl').read_text().splitlines()]
    val = [r for r in rows if 'val_joint_mae_rad' in r]
    assert val and val[0]['val_frames'] == 4 and 0 <= val[0]['val_gripper_accuracy'] <= 1
    assert train_main(['--config', 'config/train/tiny.yaml', 'dataset=/nonexistent',
                       f'out={tmp_path / "x"}']) == 1
    assert 'not a LeRobot dataset' in capsys.readouterr().err
    assert os.path.isdir(tmp_path / 'run/checkpoints/step-0000003')


@pytest.mark.parametrize('command', ['train', 'bag2dataset'])
def test_remem_vla_passes_options_to_its_subcommands(command, capsys):
    from remem_vla_ros.cli.main import main
    with pytest.raises(SystemExit) as exit_:
        main([command, '--help'])
    assert exit_.value.code == 0 and f'remem-vla {command}' in capsys.readouterr().out
