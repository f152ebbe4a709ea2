# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The slot-streaming trainer (paper section 3.3), single process or under torchrun.

    dataset --SlotStreamer--> one frame per slot --reset slots that start an episode-->
    policy.compute_loss(batch, memory) -> losses, memory (detached: TBPTT horizon 1)
    --> backward (DDP all-reduces) --> clip --> AdamW --> cosine schedule

Everything a run needs is checked before the first step (dataset, cameras, dimensions, output
directory), so a bad run fails in seconds with one message. Rank 0 writes every checkpoint,
metrics and plots; every rank's stream position, memory and RNG are gathered into it, so a
resumed run continues exactly.
"""
from __future__ import annotations

import json
import logging
import random
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.data.lerobot import DatasetError
from remem_vla_ros.data.streaming import SlotStreamer, StreamConfig, StreamError
from remem_vla_ros.model.checkpoint import CheckpointInfo, WEIGHTS_FILE, save_checkpoint
from remem_vla_ros.model.normalization import STILL_HALF_RANGE
from remem_vla_ros.model.heads import resize
from remem_vla_ros.model.policy import ReMemVLA
from remem_vla_ros.training import distributed
from remem_vla_ros.training.augmentation import add_pixel_noise
from remem_vla_ros.training.config import TrainConfig
from remem_vla_ros.training.replay import RING_FILE, ReplayBuffer
from remem_vla_ros.training.schedule import lr_factor
from remem_vla_ros.training.state import load_training_state, save_training_state

log = logging.getLogger(__name__)
CHECKPOINTS = 'checkpoints'
METRICS = 'metrics.jsonl'
# The config keys the learning-rate schedule reads: resume=true may change them.
SCHEDULE_KEYS = ('steps', 'lr', 'lr_min', 'warmup_steps')


class TrainError(RuntimeError):
    """A run cannot start (or resume); the message names what to fix."""


class _Loss(torch.nn.Module):
    """``forward`` = ``compute_loss``, so DDP sees a forward and syncs the gradients."""

    def __init__(self, policy: ReMemVLA) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, batch: dict[str, Any], memory):
        return self.policy.compute_loss(batch, memory)


def split_episodes(num_episodes: int, val_episodes: int, seed: int) -> tuple[list[int],
                                                                            list[int]]:
    """Seeded held-out split: (train, validation) episode indices."""
    order = list(range(num_episodes))
    random.Random(seed).shuffle(order)
    return sorted(order[val_episodes:]), sorted(order[:val_episodes])


def check_dataset(dataset: LeRobotDataset, policy_config) -> None:
    """Everything the model needs from the dataset; raises TrainError naming the mismatch."""
    if dataset.num_episodes == 0 or dataset.num_frames == 0:
        raise TrainError(f'{dataset.root}: the dataset has no episodes')
    missing = [c for c in policy_config.camera_names if c not in dataset.camera_names]
    if missing:
        raise TrainError(f'{dataset.root}: the model reads cameras '
                         f'{list(policy_config.camera_names)} but the dataset has '
                         f'{list(dataset.camera_names)} (missing {missing}); set '
                         f'model.camera_names or convert with those camera names')
    for key, want in (('action', policy_config.action_dim),
                      ('observation.state', policy_config.state_dim)):
        have = dataset.features[key]['shape'][0]
        if have != want:
            field = 'action_dim' if key == 'action' else 'state_dim'
            raise TrainError(f'{dataset.root}: {key} has {have} dimensions, the model expects '
                             f'{want}; set model.{field}')
    for key in ('action', 'observation.state'):
        if key not in dataset.stats or 'min' not in dataset.stats[key]:
            raise TrainError(f'{dataset.root}: meta/stats.json has no min/max for {key}, '
                             f'needed to normalise it')


def _writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / '.write-test'
        probe.write_text('')
        probe.unlink()
    except OSError as error:
        raise TrainError(f'output directory {out} is not writable: {error.strerror}') from None


def _to_torch(batch: dict[str, Any], cameras: tuple[str, ...], dataset_cameras: tuple[str, ...],
              device: torch.device) -> dict[str, Any]:
    order = [dataset_cameras.index(c) for c in cameras]
    out = {'images': torch.from_numpy(batch['images'][:, order]).to(device),
           'instructions': batch['instructions'],
           'actions': torch.from_numpy(batch['actions']).to(device),
           'action_mask': torch.from_numpy(batch['action_mask']).to(device),
           'state': torch.from_numpy(batch['state']).to(device),
           'loss_weight': torch.from_numpy(batch['loss_weight']).to(device)}
    if batch['pop_target'] is not None:
        out['pop_target'] = torch.from_numpy(batch['pop_target']).to(device)
    return out


class Trainer:

    def __init__(self, config: TrainConfig) -> None:
        self.config = config
        self.world, self.device = distributed.init(config.device)
        if not config.dataset or not config.out:
            raise TrainError('give dataset=DIR and out=DIR')
        self.out = Path(config.out)
        if self.world.main:
            _writable(self.out)
        if config.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                raise TrainError('tensorboard=true needs the tensorboard package '
                                 '(pip install tensorboard)') from None
            self.tensorboard = SummaryWriter(self.out / 'tensorboard') if self.world.main \
                else None
        else:
            self.tensorboard = None
        try:
            self.dataset = LeRobotDataset(config.dataset)
        except DatasetError as error:
            raise TrainError(str(error)) from None
        self.policy_config = config.policy_config()
        check_dataset(self.dataset, self.policy_config)
        if config.batch_size % self.world.size:
            raise TrainError(f'batch_size {config.batch_size} is not divisible by the '
                             f'{self.world.size} ranks')
        if config.val_episodes >= self.dataset.num_episodes:
            raise TrainError(f'val_episodes={config.val_episodes} leaves no training episode '
                             f'of {self.dataset.num_episodes}')
        self.train_episodes, self.val_episodes = split_episodes(
            self.dataset.num_episodes, config.val_episodes, config.seed)
        c = self.policy_config
        image = c.image_head
        try:
            self.stream = SlotStreamer(self.dataset, self.train_episodes, StreamConfig(
                slots=config.batch_size // self.world.size, chunk_size=c.action_head.chunk_size,
                pop_camera=image.camera if image.enabled else None, pop_target=image.target,
                seed=config.seed, rank=self.world.rank, world_size=self.world.size,
                prefetch_workers=config.prefetch_workers,
                prefetch_frames=config.prefetch_frames,
                keyframe_weight=config.keyframe_weight, keyframe_follow=config.keyframe_follow,
                policy_action_weight=config.policy_action_weight,
                start_slots=config.start_slots,
                start_frames=config.start_frames, stagger=config.stagger_slots))
        except StreamError as error:
            raise TrainError(str(error)) from None
        for task, frame in self.stream.partings_past_start_frames().items():
            log.warning('start slots walk frames 0-%d, but the episodes of %r first part ways '
                        'at frame %d (all make the same move before it): the start slots never '
                        'show their first decision: raise start_frames past %d',
                        config.start_frames - 1, task, frame, frame)
        # The same weights on every rank: seed before building.
        torch.manual_seed(config.seed)
        # A fine-tune's checkpoint holds a tiny backbone's weights (pretrained or seeded): its
        # backbone.pretrained directory need not exist here, as for loading it to run.
        self.policy = ReMemVLA(c, load_pretrained=not config.init).to(self.device)
        stats = self.dataset.stats
        self.policy.set_normalization(self._action_stats(stats), stats['observation.state'])
        if self.policy_config.use_state:
            names = self.dataset.state_names or [f'state[{i}]' for i in
                                                 range(self.policy_config.state_dim)]
            still = [n for n, s in zip(names, self.policy.state_normalizer.still()) if s]
            if still:    # a leak shows here (model/normalization.py says why)
                log.info('state dimensions the data holds within +-%g, fed as constants: %s',
                         STILL_HALF_RANGE, ', '.join(still))
        self.params = self.policy.trainable_parameters()
        self.optimizer = torch.optim.AdamW(self.params, lr=config.lr,
                                           weight_decay=config.weight_decay)
        self.scheduler = torch.optim.lr_scheduler.LambdaLR(
            self.optimizer, lambda s: lr_factor(s, config.steps, config.warmup_steps,
                                                config.lr, config.lr_min))
        self.loss_module = _Loss(self.policy)
        if self.world.distributed:
            from torch.nn.parallel import DistributedDataParallel
            # Unused parameters exist by design: with ema_state the memory base queries get a
            # gradient only in batches where some slot is at its episode's first frames.
            self.loss_module = DistributedDataParallel(
                self.loss_module, device_ids=[self.device] if self.device.type == 'cuda'
                else None, find_unused_parameters=True)
        self.memory = self.policy.initial_memory(self.stream.rows)
        if config.replay_frames and config.replay_frames < self.stream.rows:
            raise TrainError(f'replay_frames={config.replay_frames} is fewer than the '
                             f'{self.stream.rows} frames walked per step')
        self.replay = ReplayBuffer(config.replay_frames, seed=config.seed * 1000 +
                                   self.world.rank) if config.replay_frames else None
        self.step = 0
        self.joint_names = tuple((self.dataset.state_names or [])[:6]) or None
        # Per-rank RNG streams (DDPM noise and timesteps differ across ranks, as they should).
        torch.manual_seed(config.seed * 1000 + self.world.rank + 1)
        if config.resume:
            self._resume()
        elif config.init:
            self._init_from(Path(config.init))

    def _action_stats(self, stats: dict[str, Any]) -> dict[str, Any]:
        """The dataset's action stats, or for action_frame 'relative' the per-step range of
        the relative chunks, over every episode (as the dataset's own stats are)."""
        c = self.policy_config
        if c.action_frame == 'absolute':
            return stats['action']
        from remem_vla_ros.data.stats import chunk_range
        parts = [chunk_range(*self.dataset.read_state_action(e), c.action_head.chunk_size,
                             c.relative_joints) for e in range(self.dataset.num_episodes)]
        return {'min': np.min([p['min'] for p in parts], 0).tolist(),
                'max': np.max([p['max'] for p in parts], 0).tolist()}

    # -- checkpoints -------------------------------------------------------------------------

    def _checkpoint_dirs(self) -> list[Path]:
        return sorted((self.out / CHECKPOINTS).glob('step-*'))

    def _load_weights(self, directory: Path, verb: str, strict: bool = True) -> None:
        """The weights of the checkpoint at ``directory`` into the policy, after checking that
        it fits this run (cameras, joints, fps, model config). :param verb: 'init' or
        'resume', for the error."""
        from safetensors.torch import load_file

        from remem_vla_ros.model.checkpoint import CheckpointError, external_weights, read_info
        try:
            info = read_info(directory)
            info.check_matches(camera_names=self.policy_config.camera_names,
                               joint_names=self.joint_names, fps=self.dataset.fps)
        except CheckpointError as error:
            raise TrainError(f'cannot {verb} from {directory}: {error}') from None
        if info.config != self.policy_config:
            raise TrainError(f'cannot {verb} from {directory}: its model config differs from '
                             f'this run\'s (config hash {info.config.hash()} vs '
                             f'{self.policy_config.hash()}); use the same preset and overrides')
        missing, unexpected = self.policy.load_state_dict(
            load_file(str(directory / WEIGHTS_FILE)), strict=False)
        # A pretrained Qwen3-VL backbone comes from backbone.pretrained, not the checkpoint.
        missing = sorted(set(missing) - external_weights(self.policy))
        if strict and (missing or unexpected):
            raise TrainError(f'cannot {verb} from {directory}: its weights do not fit this '
                             f'model (missing {missing[:5]}, unexpected {unexpected[:5]})')

    def _init_from(self, directory: Path) -> None:
        """Fine-tune: the weights of the checkpoint at ``directory``, including its
        normalization (its head was trained in that space, so the new data is read in it
        too); the optimizer, schedule, stream and memory start fresh."""
        self._load_weights(directory, 'init')     # strict: no tensor left at random
        log.info('initialised from the weights of %s', directory)

    def _resume(self) -> None:
        dirs = [d for d in self._checkpoint_dirs() if (d / 'training_state.json').is_file()]
        if not dirs:
            raise TrainError(f'resume=true but {self.out / CHECKPOINTS} holds no checkpoint')
        directory = dirs[-1]
        self._load_weights(directory, 'resume', strict=False)
        state = load_training_state(directory, self.optimizer, self.scheduler,
                                    self.world.rank, self.device)
        if state['ranks'] != self.world.size:
            raise TrainError(f'{directory} was written by {state["ranks"]} ranks, this run has '
                             f'{self.world.size}: resume with the same number of processes')
        self.step = state['step']
        if self.step > self.config.steps:
            raise TrainError(f'{directory} is at step {self.step}, past steps='
                             f'{self.config.steps}: give steps > {self.step} to train on')
        self._resume_schedule(state['config'])
        self.memory = state['memory']
        self.stream.load_state_dict(state['stream'])
        torch.set_rng_state(state['rng'])
        log.info('resumed from %s at step %d', directory, self.step)
        if self.replay is not None:
            ring = directory / RING_FILE.format(rank=self.world.rank)
            if ring.is_file():
                try:
                    self.replay.load(ring, self.device)
                except ValueError as error:
                    raise TrainError(f'cannot resume from {directory}: {error}') from None
            else:
                log.info('replay_frames: %s has no replay ring (a run without replay wrote '
                         'it), so the ring starts empty and this resumed run is not '
                         'bit-identical to an uninterrupted one', directory)

    def _resume_schedule(self, saved: dict[str, Any]) -> None:
        """The schedule of this run's config from the resumed step on. The scheduler's
        saved state holds the lr the run started with (``base_lrs``), which would override
        a changed ``lr``; a changed ``steps`` stretches the cosine, so the rate jumps back up
        (a warm restart): both are said in the log."""
        c = self.config
        rate = c.lr * lr_factor(self.step, c.steps, c.warmup_steps, c.lr, c.lr_min)
        before = self.optimizer.param_groups[0]['lr']
        self.scheduler.base_lrs = [c.lr] * len(self.optimizer.param_groups)
        for group in self.optimizer.param_groups:
            group['lr'] = rate
        changed = [f'{key} {saved[key]} -> {getattr(c, key)}' for key in SCHEDULE_KEYS
                   if key in saved and saved[key] != getattr(c, key)]
        if changed:
            log.info('resumed with another schedule (%s): the learning rate at step %d is '
                     '%.3g, was %.3g', ', '.join(changed), self.step, rate, before)

    def _info(self) -> CheckpointInfo:
        joints = self.joint_names or CheckpointInfo(self.policy_config).joint_names
        shape = self.dataset.image_shape
        return CheckpointInfo(self.policy_config, fps=self.dataset.fps, joint_names=joints,
                              extra={'dataset': str(self.config.dataset), 'step': self.step,
                                     'train_config': self.config.to_dict(),
                                     'tasks': sorted({self.dataset.task(e) for e in
                                                      range(self.dataset.num_episodes)}),
                                     # policy_node crops + resizes live frames to this square
                                     'image_size': shape[0] if shape else None})

    def save(self) -> Path:
        """A checkpoint at this step (model + training state), written by rank 0."""
        streams = distributed.all_gather(self.world, self.stream.state_dict())
        memory = {k: getattr(self.memory, k).cpu() for k in ('step', 'frame', 'chunk',
                                                             'chunk_capture')}
        memories = distributed.all_gather(self.world, memory)
        rngs = distributed.all_gather(self.world, torch.get_rng_state())
        directory = self.out / CHECKPOINTS / f'step-{self.step:07d}'
        if self.world.main:
            from remem_vla_ros.model.memory import MemoryState
            save_checkpoint(self.policy, directory, self._info())
            save_training_state(directory, step=self.step, optimizer=self.optimizer,
                                scheduler=self.scheduler,
                                memories=[MemoryState(**m) for m in memories], streams=streams,
                                rng_states=rngs, config=self.config.to_dict())
        distributed.barrier(self.world)
        if self.replay is not None:
            # Every rank its own ring. Only the newest checkpoint keeps one: a ring holds
            # replay_frames frames at the model's image size (tiny preset, 1536: the camera
            # pairs alone are 38 MB) and their memory states.
            name = RING_FILE.format(rank=self.world.rank)
            self.replay.save(directory / name)
            for older in self._checkpoint_dirs():
                if older != directory:
                    (older / name).unlink(missing_ok=True)
            distributed.barrier(self.world)
        return directory

    # -- validation --------------------------------------------------------------------------

    @torch.no_grad()
    def validate(self) -> dict[str, float]:
        """Open-loop action error on held-out episodes, streamed in order with memory."""
        if not self.val_episodes:
            return {}
        self.policy.eval()
        cams = self.policy_config.camera_names
        errors, gripper_hits, count = [], 0, 0
        generator = torch.Generator(device=self.device).manual_seed(0)
        for episode in self.val_episodes:
            memory = self.policy.initial_memory(1)
            for k, frame in enumerate(self.dataset.frames(episode)):
                if k >= self.config.val_max_frames:
                    break
                images = torch.from_numpy(np.stack([frame.images[c] for c in cams]))[None]
                chunk, memory, _ = self.policy.sample_actions(
                    {'images': images.to(self.device), 'instructions': [frame.task],
                     'state': torch.from_numpy(frame.state)[None].to(self.device)},
                    memory, generator)
                first = chunk[0, 0].cpu().numpy()
                errors.append(np.abs(first[:-1] - frame.action[:-1]).mean())
                gripper_hits += int((first[-1] > 0.5) == (frame.action[-1] > 0.5))
                count += 1
        self.policy.train()
        return {'val_joint_mae_rad': float(np.mean(errors)),
                'val_gripper_accuracy': gripper_hits / max(count, 1), 'val_frames': count}

    # -- the loop ----------------------------------------------------------------------------

    def train_step(self) -> dict[str, float]:
        batch = self.stream.next_batch()
        wait = batch['data_wait_s']
        started = time.perf_counter()
        reset = torch.from_numpy(batch['reset']).to(self.device)
        self.memory = self.policy.reset_memory(self.memory, reset)
        tensors = _to_torch(batch, self.policy_config.camera_names, self.dataset.camera_names,
                            self.device)
        if self.config.image_noise:
            # At the backbone's input size: the model's own resize would average the noise away.
            tensors['images'] = add_pixel_noise(
                resize(tensors['images'], self.policy_config.image_size), self.config.image_noise)
        if self.replay is not None:
            # The walk carries the memory on; the loss reads frames drawn from the ring.
            tensors = self._shrink(tensors)
            fed = self.memory
            self.memory = self.policy.advance_memory(tensors['images'],
                                                     tensors['instructions'], fed)
            self.replay.add(tensors, fed)
            losses, _ = self.loss_module(*self.replay.sample(self.stream.rows))
        else:
            losses, self.memory = self.loss_module(tensors, self.memory)
        self.optimizer.zero_grad(set_to_none=True)
        losses['loss'].backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(self.params, self.config.grad_clip)
        self.optimizer.step()
        self.scheduler.step()
        self.step += 1
        if self.device.type == 'cuda':
            torch.cuda.synchronize(self.device)
        compute = time.perf_counter() - started
        self.last_batch = batch
        return {'loss': float(losses['loss'].detach()), 'action_loss': float(losses['action']),
                'image_loss': float(losses['image']), 'grad_norm': float(grad_norm),
                'lr': self.scheduler.get_last_lr()[0], 'data_wait_s': wait,
                'compute_s': compute,
                'frames_per_s': self.config.batch_size / max(wait + compute, 1e-9)}

    def _shrink(self, tensors: dict[str, Any]) -> dict[str, Any]:
        """Images and POP targets at the sizes the model reads them (what the ring keeps)."""
        c = self.policy_config
        tensors['images'] = resize(tensors['images'], c.image_size)
        if 'pop_target' in tensors:
            tensors['pop_target'] = resize(tensors['pop_target'], c.image_head.image_size)
        return tensors

    def fit(self) -> Path:
        """Train to ``steps``; checkpoint, validate and log on the way. :return: ``out``."""
        from tqdm import tqdm

        c = self.config
        self.policy.train()
        metrics_path = self.out / METRICS
        bar = tqdm(total=c.steps, initial=self.step, unit='step', desc='train',
                   disable=not (c.progress and self.world.main))
        window: list[dict[str, float]] = []
        try:
            while self.step < c.steps:
                row = self.train_step()
                window.append(row)
                if self.step % c.log_every == 0 or self.step == c.steps:
                    summary = {k: float(np.mean([w[k] for w in window])) for k in window[0]}
                    summary['loss'] = distributed.mean(self.world, summary['loss'], self.device)
                    summary['lr'] = row['lr']
                    window = []
                    self._log({'step': self.step, **summary}, metrics_path)
                    bar.set_postfix(loss=f'{summary["loss"]:.4f}',
                                    wait=f'{summary["data_wait_s"] * 1e3:.0f}ms',
                                    compute=f'{summary["compute_s"] * 1e3:.0f}ms')
                if self.val_episodes and (self.step % c.val_every == 0 or self.step == c.steps):
                    if self.world.main:
                        self._log({'step': self.step, **self.validate()}, metrics_path)
                    distributed.barrier(self.world)
                if self.step % c.checkpoint_every == 0 or self.step == c.steps:
                    self.save()
                bar.update(1)
        finally:
            bar.close()
            self.stream.close()
        if self.world.main:
            save_checkpoint(self.policy, self.out, self._info())   # out/ loads as a checkpoint
            plot_metrics(metrics_path, self.out / 'curves.png')
        distributed.barrier(self.world)
        distributed.shutdown(self.world)
        return self.out

    def _log(self, row: dict[str, Any], path: Path) -> None:
        if not self.world.main:
            return
        with open(path, 'a') as f:
            f.write(json.dumps(row) + '\n')
        if self.tensorboard is not None:
            for key, value in row.items():
                if key != 'step':
                    self.tensorboard.add_scalar(key, value, row['step'])


def plot_metrics(metrics: Path, out: Path) -> None:
    """Loss, learning rate and validation curves from metrics.jsonl into one figure."""
    if not metrics.is_file():
        return
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rows = [json.loads(line) for line in metrics.read_text().splitlines() if line]
    train = [r for r in rows if 'loss' in r]
    val = [r for r in rows if 'val_joint_mae_rad' in r]
    panels = [('loss', ['loss', 'action_loss', 'image_loss']), ('lr', ['lr']),
              ('seconds per step', ['data_wait_s', 'compute_s'])]
    if val:
        panels.append(('validation', ['val_joint_mae_rad']))
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.2))
    for ax, (title, keys) in zip(np.atleast_1d(axes), panels):
        source = val if title == 'validation' else train
        for key in keys:
            ax.plot([r['step'] for r in source], [r[key] for r in source], label=key)
        ax.set_title(title)
        ax.set_xlabel('step')
        if title == 'loss':
            ax.set_yscale('log')
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
