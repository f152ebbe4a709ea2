# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Replayed slot streaming: the ring keeps the last frames walked with the memory each was fed,
and the loss reads frames drawn from it."""
import pytest
import torch

from remem_vla_ros.model.memory import MemoryState
from remem_vla_ros.training.config import TrainConfigError, load_train_config
from remem_vla_ros.training.replay import ReplayBuffer
from remem_vla_ros.training.trainer import Trainer, TrainError
from fake_dataset import write_dataset


def walked(first: int, rows: int = 3) -> tuple[dict, MemoryState]:
    """A batch whose every entry says which frame it is (frame ids first, first+1, ...)."""
    ids = torch.arange(first, first + rows)
    batch = {'images': ids.view(-1, 1, 1, 1, 1).expand(rows, 2, 4, 4, 3).to(torch.uint8),
             'actions': ids.view(-1, 1, 1).float().expand(rows, 5, 7),
             'action_mask': torch.ones(rows, 5, dtype=torch.bool),
             'state': ids.view(-1, 1).float().expand(rows, 7),
             'loss_weight': ids.float(), 'pop_target': None,
             'instructions': [f'frame {i}' for i in ids.tolist()]}
    memory = MemoryState(step=ids, frame=ids.view(-1, 1, 1).float().expand(rows, 2, 8),
                         chunk=-ids.view(-1, 1, 1).float().expand(rows, 2, 8),
                         chunk_capture=2 * ids.view(-1, 1, 1).float().expand(rows, 2, 8))
    return batch, memory


def test_the_ring_keeps_the_last_frames_and_serves_each_with_its_memory():
    ring = ReplayBuffer(capacity=7, seed=0)
    for first in range(0, 12, 3):                   # frames 0..11; the ring keeps 5..11
        ring.add(*walked(first))
    assert len(ring) == 7
    batch, memory = ring.sample(200)
    ids = batch['state'][:, 0].long()
    assert set(ids.tolist()) == set(range(5, 12))   # every kept frame comes, no older one
    assert batch['instructions'] == [f'frame {i}' for i in ids.tolist()]
    assert torch.equal(batch['images'][:, 0, 0, 0, 0].long(), ids)
    assert torch.equal(batch['loss_weight'].long(), ids) and 'pop_target' not in batch
    assert torch.equal(memory.step, ids)
    assert torch.equal(memory.frame[:, 0, 0].long(), ids)
    assert torch.equal(memory.chunk[:, 0, 0].long(), -ids)
    assert torch.equal(memory.chunk_capture[:, 0, 0].long(), 2 * ids)


def test_the_ring_refuses_what_it_cannot_serve():
    ring = ReplayBuffer(capacity=2)
    with pytest.raises(ValueError, match='replay ring is empty'):
        ring.sample(1)
    with pytest.raises(ValueError, match='does not fit a replay ring of 2'):
        ring.add(*walked(0, rows=3))
    with pytest.raises(ValueError, match='>= 1'):
        ReplayBuffer(capacity=0)


def test_a_saved_ring_loads_back_and_draws_what_the_original_would(tmp_path):
    ring = ReplayBuffer(capacity=7, seed=3)
    for first in range(0, 12, 3):
        ring.add(*walked(first))
    ring.sample(5)                                  # the draw generator has moved on
    ring.save(tmp_path / 'ring.safetensors')
    loaded = ReplayBuffer(capacity=7, seed=99)      # another seed: the saved state must win
    loaded.load(tmp_path / 'ring.safetensors', torch.device('cpu'))
    assert (len(loaded), loaded.next) == (len(ring), ring.next)
    for _ in range(2):                              # and after a write, the same again
        (a, ma), (b, mb) = ring.sample(9), loaded.sample(9)
        assert a['instructions'] == b['instructions']
        for key in ('images', 'actions', 'action_mask', 'state', 'loss_weight'):
            assert torch.equal(a[key], b[key]), key
        assert torch.equal(ma.frame, mb.frame) and torch.equal(ma.step, mb.step)
        ring.add(*walked(20))
        loaded.add(*walked(20))
    with pytest.raises(ValueError, match='holds a replay ring of 7 frames, this run has '
                                         'replay_frames=8'):
        ReplayBuffer(capacity=8).load(tmp_path / 'ring.safetensors', torch.device('cpu'))


@pytest.fixture(scope='module')
def dataset(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp('ds'), (12, 7, 9, 15, 5, 10))


def config(dataset, out, *extra):
    return load_train_config('config/train/tiny.yaml', [
        f'dataset={dataset}', f'out={out}', 'batch_size=3', 'steps=40', 'progress=false',
        'model.image_size=32', 'model.image_head.image_size=16', *extra])


def test_a_replay_run_walks_the_memory_and_trains_on_frames_from_the_ring(dataset, tmp_path):
    trainer = Trainer(config(dataset, tmp_path / 'run', 'replay_frames=12', 'lr=2e-3',
                             'log_every=5', 'checkpoint_every=1000'))
    read = []
    original = trainer.policy.compute_loss

    def spy(batch, memory):
        read.append((batch['state'].clone(), memory.step.clone()))
        return original(batch, memory)

    trainer.policy.compute_loss = spy
    walked, losses = [], []
    for _ in range(40):
        losses.append(trainer.train_step()['loss'])
        walked.append(torch.from_numpy(trainer.last_batch['state']))
        # Every frame the loss read is one the ring holds, with the memory step it was fed.
        ring = trainer.replay.tensors
        states, steps = read[-1]
        for s, t in zip(states, steps):
            held = [i for i in range(len(trainer.replay)) if torch.equal(ring['state'][i], s)]
            assert held and any(int(ring['memory.step'][i]) == int(t) for i in held)
    assert len(trainer.replay) == 12 and len(read) == 40
    # The walk carried the memory on (one tick a step) ...
    assert trainer.memory.step.max() > 0
    # ... and the loss did not just read the frames walked that step.
    assert any(not torch.equal(w, r) for w, (r, _) in zip(walked, read))
    assert sum(losses[-5:]) / 5 < 0.8 * sum(losses[:5]) / 5, losses


def test_replay_settings_that_cannot_work_are_refused(dataset, tmp_path):
    with pytest.raises(TrainConfigError, match='replay_frames must be >= 0'):
        config(dataset, tmp_path / 'a', 'replay_frames=-1')
    with pytest.raises(TrainError, match='replay_frames=2 is fewer than the 3 frames walked'):
        Trainer(config(dataset, tmp_path / 'b', 'replay_frames=2'))


def test_only_the_newest_checkpoint_keeps_the_ring_and_resume_needs_the_same_size(dataset,
                                                                                   tmp_path):
    Trainer(config(dataset, tmp_path / 'run', 'replay_frames=6', 'steps=6',
                   'checkpoint_every=2')).fit()
    rings = sorted(p.parent.name for p in (tmp_path / 'run/checkpoints').glob('*/replay_ring*'))
    assert rings == ['step-0000006']
    with pytest.raises(TrainError, match='holds a replay ring of 6 frames, this run has '
                                         'replay_frames=9'):
        Trainer(config(dataset, tmp_path / 'run', 'replay_frames=9', 'steps=8', 'resume=true'))
    # Nothing was trained or written by the refused resume.
    assert sorted(p.name for p in (tmp_path / 'run/checkpoints').iterdir()) == [
        'step-0000002', 'step-0000004', 'step-0000006']
