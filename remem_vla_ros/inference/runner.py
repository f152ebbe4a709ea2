# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""PolicyRunner: a checkpoint -> one action chunk per tick, with the episode's memory.

The runner owns what deployment must keep between ticks: the memory state (frame and chunk
level, the episode step) and the instruction. ``infer`` is one tick of the same policy code the
trainer ran; ``reset`` starts an episode; ``rollback`` undoes the last tick's memory update
(used when its output was unusable); ``snapshot``/``restore`` persist an episode across a
restart of the node (safetensors + json, no pickle).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from remem_vla_ros.model.checkpoint import load_checkpoint
from remem_vla_ros.model.memory import MemoryState

MEMORY_FIELDS = ('step', 'frame', 'chunk', 'chunk_capture')


@dataclass
class Inference:
    chunk: np.ndarray                 # (K, A) robot units: 6 joint positions + gripper
    pop: np.ndarray | None            # (S, S, 3) uint8 RGB, when asked for
    forward_ms: float                 # the whole tick of the model, DDIM included
    ddim_ms: float


class PolicyRunner:

    def __init__(self, checkpoint: str | Path, device: str = 'cpu', ddim_steps: int = 0,
                 seed: int = 0) -> None:
        self.device = torch.device(device)
        self.policy, self.info = load_checkpoint(checkpoint, str(self.device))
        self.checkpoint = Path(checkpoint)
        head = self.policy.config.action_head
        if ddim_steps != 0 and not head.fits_ddim_steps(ddim_steps):
            raise ValueError(f'ddim_steps must be in [1, {head.train_steps}] (the checkpoint\'s '
                             f'DDPM timesteps), or 0 for its own {head.sample_steps}; got '
                             f'{ddim_steps}')
        self.ddim_steps = ddim_steps or head.sample_steps
        self.seed = seed
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        # Cameras were cropped and resized to this square when the dataset was made; live
        # frames get the same treatment before the model's own resize.
        self.image_size = int(self.info.extra.get('image_size', 256))
        self.instruction = ''
        self.memory = self.policy.initial_memory(1)
        self._previous = self.memory
        self._ddim_ms = 0.0
        sample = self.policy.action_head.sample

        def timed_sample(*args, **kwargs):
            start = time.perf_counter()
            out = sample(*args, **kwargs)
            self._ddim_ms = (time.perf_counter() - start) * 1e3
            return out

        self.policy.action_head.sample = timed_sample

    @property
    def relative_joints(self) -> int:
        """Joints whose chunk is relative to the joint state (PolicyConfig.shifted_joints; what
        ControllerConfig.relative_joints takes), 0 for an absolute-frame checkpoint."""
        return self.policy.config.shifted_joints

    @property
    def step(self) -> int:
        """The episode step of the next tick (frames seen so far)."""
        return int(self.memory.step[0])

    @property
    def previous_memory(self):
        """The memory before the last tick (what ``rollback`` restores)."""
        return self._previous

    def reset(self, instruction: str | None = None, noise_seed: int | None = None) -> None:
        """A new episode: both memory levels cleared, step 0, the DDIM noise reseeded.

        :param noise_seed: this episode's DDIM noise stream. None: the runner's ``seed``, so
            the same observations give the same chunks as in the previous episode (a replay);
            an evaluation passes each episode's own seed, or every episode of a scene that
            differs only by the seed would be the same rollout."""
        if instruction is not None:
            self.instruction = instruction
        self.memory = self.policy.initial_memory(1)
        self._previous = self.memory
        self.generator.manual_seed(self.seed if noise_seed is None else noise_seed)

    def observation(self, images: dict[str, np.ndarray], state: np.ndarray | None = None
                    ) -> dict[str, Any]:
        """The policy's batch of one for these frames and state, as ``infer`` feeds it."""
        views = np.stack([images[name] for name in self.info.camera_names])     # (V, H, W, 3)
        observation = {'images': torch.from_numpy(views)[None].to(self.device),
                       'instructions': [self.instruction]}
        if self.policy.config.use_state:
            observation['state'] = torch.as_tensor(state, dtype=torch.float32,
                                                   device=self.device)[None]
        return observation

    def infer(self, images: dict[str, np.ndarray], state: np.ndarray | None = None,
              want_pop: bool = False) -> Inference:
        """One tick. :param images: camera name -> (H, W, 3) uint8 RGB, the checkpoint's
        cameras (any extra ones are ignored)."""
        observation = self.observation(images, state)
        start = time.perf_counter()
        chunk, memory, extras = self.policy.sample_actions(
            observation, self.memory, self.generator, return_pop=want_pop,
            steps=self.ddim_steps)
        forward_ms = (time.perf_counter() - start) * 1e3
        self._previous, self.memory = self.memory, memory
        pop = extras['pop'][0].cpu().numpy() if 'pop' in extras else None
        return Inference(chunk[0].double().cpu().numpy(), pop, forward_ms, self._ddim_ms)

    def rollback(self) -> None:
        """Forget the last tick: its output was not used, so its observation should not count."""
        self.memory = self._previous

    # -- persistence -----------------------------------------------------------------------

    def snapshot(self, path: Path) -> None:
        """Write the episode (memory, step, instruction) atomically to ``path``(.json)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + '.tmp')
        save_file({f: getattr(self.memory, f).detach().cpu().contiguous()
                   for f in MEMORY_FIELDS}, str(tmp))
        meta = path.with_name(path.name + '.json')
        meta_tmp = meta.with_name(meta.name + '.tmp')
        meta_tmp.write_text(json.dumps({'instruction': self.instruction,
                                        'config_hash': self.info.config.hash(),
                                        'checkpoint': str(self.checkpoint)}))
        os.replace(tmp, path)
        os.replace(meta_tmp, meta)

    def restore(self, path: Path) -> bool:
        """Continue the episode saved at ``path``; False if there is none for this model."""
        path = Path(path)
        meta = path.with_name(path.name + '.json')
        if not path.is_file() or not meta.is_file():
            return False
        info = json.loads(meta.read_text())
        if info.get('config_hash') != self.info.config.hash():
            return False
        tensors = load_file(str(path))
        self.memory = MemoryState(**{f: tensors[f].to(self.device) for f in MEMORY_FIELDS})
        self._previous = self.memory
        self.instruction = info['instruction']
        return True
