# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Slot-based streaming (paper section 3.3): B slots, each walking one episode frame by frame.

Every step takes the next frame of every slot. When a slot's episode ends, the slot takes the
next episode from a shuffled queue and its ``reset`` flag is set for that first frame, so the
trainer hard-resets exactly that slot's memory. No padding, no truncation: episodes of any
length are consumed whole, once per pass. The queue of a pass is a seeded shuffle of all
training episodes, dealt round-robin to ranks, so ranks see disjoint episodes.

The action target at frame t is the chunk actions[t : t + K]; past the episode's end it is
padded with the last action (the robot holding still) and ``action_mask`` is False there, so
those steps add nothing to the loss. ``loss_weight`` weights each frame's action loss: 1, or
``keyframe_weight`` at departure keyframes (data/keyframes.py), times ``policy_action_weight``
(0 by default) where the policy drove the frame rather than the expert (HG-DAgger takeover
demos; the dataset's is_expert_action column).

Start slots (``start_slots``, off by default; not in the paper) are extra slots that walk only
the first ``start_frames`` frames of an episode, then draw another (seeded) and reset. An
episode's start is where the arm rests and only the scene says where to go (the block's pad),
but the stream shows it once per episode; the policy then learns to copy its own motion and
ignore the scene there (BENCHMARKS.md, the memory ablation). Start slots show those frames as
often as needed, with exact memory: they walk them in order from a reset, as any slot does.
Their rows come after the stream's in every batch. Where every episode first makes the same
move (long_horizon: 2 s to READY, its episodes part at frame 22), start slots shorter than that
show none of the decision; the trainer warns (``partings_past_start_frames``).

Staggered phases (``stagger``, on by default; not in the paper). Every slot starts at step 0, so
over episodes of one length (the simulated demos: all 193 frames) the slots would walk in
lockstep forever: every batch holds B copies of one phase of the task, and a phase a few frames
long (the spatial return's decision) is trained on in a burst once per episode length and then
overwritten by ~190 steps of the other phases. Slot i therefore first walks a lead-in: the first
``i * L / B`` frames of a drawn episode (L the mean episode length), from a reset and in order
like any walk, then its queue. The slots' phases stay spread over the episode after that; with
episodes of many lengths they spread on their own, and the lead-in changes little.

Frames are decoded ahead by a thread pool (OpenCV releases the GIL): while the model trains on
step n, the next ``prefetch_frames`` frames of every slot are being decoded.
"""
from __future__ import annotations

import random
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from remem_vla_ros.data.chunks import chunk_indices
from remem_vla_ros.data.dataset import EpisodeData, LeRobotDataset
from remem_vla_ros.data.image_codec import decode_bytes
from remem_vla_ros.data.keyframes import first_parting, keyframe_weights


LEAD_IN_KEY = 2 ** 31      # RNG key of lead-in draws; start-slot draws count up from 0


class StreamError(ValueError):
    """The streamer cannot serve this dataset split as configured."""


@dataclass(frozen=True)
class StreamConfig:
    slots: int                       # B on this rank
    chunk_size: int                  # K
    pop_camera: str | None = None    # camera of the past-observation target (None: no target)
    pop_target: str = 'first'        # 'first' frame of the episode, or 'past:M' = frame t - M
    seed: int = 0
    rank: int = 0
    world_size: int = 1
    prefetch_workers: int = 2
    prefetch_frames: int = 4
    keyframe_weight: float = 1.0     # action-loss weight of departure keyframes (1: uniform)
    keyframe_follow: int = 0         # frames after each keyframe that get its weight too
    # Action-loss weight factor of the frames the policy drove (is_expert_action false, before
    # an HG-DAgger takeover): 0 trains on the expert's actions alone; the frames still walk
    # memory, so the expert's answer is learnt from the history the policy made.
    policy_action_weight: float = 0.0
    start_slots: int = 0             # extra slots that walk only episodes' first frames
    start_frames: int = 10           # how many first frames a start slot walks
    stagger: bool = True             # slot i first walks a lead-in of i * L / B frames


@dataclass
class _Slot:
    start: bool = False          # a start slot: walks only an episode's first frames
    episode: int = -1
    frame: int = 0
    end: int = 0                 # the frame it leaves the episode at
    data: EpisodeData | None = None
    pending: dict[int, Future] | None = None
    pop_first: Future | None = None
    weights: np.ndarray | None = None     # (T,) action-loss weight per frame
    lead_in: int = 0             # frames of the lead-in still to walk before the queue


class SlotStreamer:
    """Batches of one frame per slot, in episode order per slot."""

    def __init__(self, dataset: LeRobotDataset, episodes: list[int], config: StreamConfig
                 ) -> None:
        self.dataset = dataset
        self.episodes = sorted(episodes)
        self.config = config
        per_rank = len(self.episodes) // config.world_size
        if per_rank < config.slots:
            raise StreamError(f'{len(self.episodes)} training episodes give {per_rank} per '
                              f'rank, fewer than the {config.slots} slots per rank: lower '
                              f'batch_size or add episodes')
        self.cameras = dataset.camera_names
        self.pass_index = 0
        self.position = 0
        self.queue = self._queue(0)
        mean_length = np.mean([dataset.episode_length(e) for e in self.episodes])
        # Lead-ins of i / B of the mean episode length (none without stagger).
        self.slots = [_Slot(lead_in=int(i * mean_length / config.slots) if config.stagger
                            else 0) for i in range(config.slots)] + \
            [_Slot(start=True) for _ in range(config.start_slots)]
        self.pool = ThreadPoolExecutor(max_workers=config.prefetch_workers,
                                       thread_name_prefix='slot-decode')
        self.started = False
        self.start_draws = 0                         # episodes drawn for the start slots
        # Start slots: episode -> its first frames and its loss weights (they come back often).
        self.prefixes: dict[int, tuple[EpisodeData, np.ndarray]] = {}

    def _queue(self, pass_index: int) -> list[int]:
        """This rank's share of pass ``pass_index``: the same shuffle on every rank, dealt
        round-robin, cut to a length every rank has (so ranks step in lockstep)."""
        order = list(self.episodes)
        random.Random(self.config.seed * 1_000_003 + pass_index).shuffle(order)
        per_rank = len(order) // self.config.world_size
        return order[self.config.rank::self.config.world_size][:per_rank]

    def _next_episode(self) -> int:
        if self.position == len(self.queue):
            self.pass_index += 1
            self.position = 0
            self.queue = self._queue(self.pass_index)
        episode = self.queue[self.position]
        self.position += 1
        return episode

    def _decode(self, data: EpisodeData, t: int) -> np.ndarray:
        return np.stack([decode_bytes(data.images[c][t]) for c in self.cameras])  # (V, H, W, 3)

    def _weights(self, data: EpisodeData) -> np.ndarray:
        weights = keyframe_weights(data.state, data.action, self.config.chunk_size,
                                   self.config.keyframe_weight, self.config.keyframe_follow)
        return np.where(data.expert, weights, weights * self.config.policy_action_weight)

    def _read(self, slot: _Slot, episode: int) -> tuple[EpisodeData, np.ndarray]:
        """The episode and its per-frame action-loss weights."""
        if not slot.start:
            data = self.dataset.read_episode(episode)
            return data, self._weights(data)
        if episode not in self.prefixes:      # keep only the frames a start slot decodes
            data = self.dataset.read_episode(episode)
            keep = self.config.start_frames
            self.prefixes[episode] = (EpisodeData({c: v[:keep] for c, v in data.images.items()},
                                                  data.state, data.action, data.task,
                                                  data.expert),
                                      self._weights(data))
        return self.prefixes[episode]

    def _draw(self, *key: int) -> int:
        """An episode drawn from this rank's share, by an RNG seeded with ``key``: the same
        draw on a resumed run."""
        pool = sorted(set(self.queue))
        rng = np.random.default_rng([self.config.seed, self.config.rank, *key])
        return pool[int(rng.integers(len(pool)))]

    def _draw_start_episode(self) -> int:
        """A start slot's next episode, seeded by the draw count."""
        self.start_draws += 1
        return self._draw(self.start_draws - 1)

    def _draw_lead_in_episode(self, slot: int) -> int:
        """The episode a slot's lead-in walks, outside the pass (the pass still gives every
        episode once); LEAD_IN_KEY keeps its draws apart from the start slots'."""
        return self._draw(LEAD_IN_KEY, slot)

    def _load(self, slot: _Slot, episode: int, frame: int, end: int | None = None) -> None:
        """:param end: the frame to leave the episode at (None: its end; a start slot's
            ``start_frames``)."""
        slot.episode, slot.frame = episode, frame
        slot.data, slot.weights = self._read(slot, episode)
        slot.end = slot.data.length if not slot.start else \
            min(slot.data.length, self.config.start_frames)
        if end is not None:
            slot.end = min(slot.end, end)
        slot.pending = {}
        camera = self.config.pop_camera
        if camera is not None and self.config.pop_target == 'first':
            slot.pop_first = self.pool.submit(
                lambda d=slot.data: decode_bytes(d.images[camera][0]))

    def _ensure_ahead(self, slot: _Slot) -> None:
        end = min(slot.frame + self.config.prefetch_frames, slot.end)
        for t in range(slot.frame, end):
            if t not in slot.pending:
                slot.pending[t] = self.pool.submit(self._decode, slot.data, t)

    def _pop_target(self, slot: _Slot) -> np.ndarray | None:
        camera = self.config.pop_camera
        if camera is None:
            return None
        if self.config.pop_target == 'first':
            return slot.pop_first.result()
        past = max(slot.frame - int(self.config.pop_target.split(':')[1]), 0)
        return decode_bytes(slot.data.images[camera][past])

    def next_batch(self) -> dict[str, Any]:
        """One frame of every slot.

        :return: ``images`` (B, V, H, W, 3) uint8, ``instructions``, ``actions`` (B, K, A),
            ``action_mask`` (B, K) bool, ``state`` (B, S), ``pop_target`` (B, H, W, 3) or None,
            ``reset`` (B,) bool (first frame of a new episode), ``loss_weight`` (B,) float32,
            ``episode`` and ``frame`` (B,),
            ``data_wait_s`` (time spent waiting for decoded frames).
        """
        started = time.perf_counter()
        K = self.config.chunk_size
        for i, slot in enumerate(self.slots):
            if slot.data is None or slot.frame >= slot.end:
                if slot.lead_in:
                    self._load(slot, self._draw_lead_in_episode(i), 0, end=slot.lead_in)
                    slot.lead_in = 0
                else:
                    self._load(slot, self._draw_start_episode() if slot.start
                               else self._next_episode(), 0)
            self._ensure_ahead(slot)
        images, actions, masks, states, pops = [], [], [], [], []
        for slot in self.slots:
            images.append(slot.pending.pop(slot.frame).result())
            T = slot.data.length
            actions.append(slot.data.action[chunk_indices(slot.frame, K, T)])
            masks.append(np.arange(slot.frame, slot.frame + K) < T)
            states.append(slot.data.state[slot.frame])
            pops.append(self._pop_target(slot))
        batch = {
            'images': np.stack(images), 'instructions': [s.data.task for s in self.slots],
            'actions': np.stack(actions), 'action_mask': np.stack(masks),
            'state': np.stack(states),
            'pop_target': None if pops[0] is None else np.stack(pops),
            'reset': np.array([s.frame == 0 for s in self.slots]),
            'loss_weight': np.array([s.weights[s.frame] for s in self.slots], np.float32),
            'episode': np.array([s.episode for s in self.slots]),
            'frame': np.array([s.frame for s in self.slots]),
        }
        for slot in self.slots:
            slot.frame += 1
            if slot.frame < slot.end:
                self._ensure_ahead(slot)     # decode on while the model trains on this batch
        batch['data_wait_s'] = time.perf_counter() - started
        return batch

    def partings_past_start_frames(self) -> dict[str, int]:
        """Tasks whose training episodes first part ways (keyframes.first_parting) at or after
        frame ``start_frames``, each with that frame: their start slots walk only frames every
        episode shares, never the first decision. Empty without start slots."""
        if not self.config.start_slots:
            return {}
        by_task: dict[str, list[np.ndarray]] = {}
        for episode in self.episodes:
            by_task.setdefault(self.dataset.task(episode), []).append(
                self.dataset.read_state_action(episode)[1])
        partings = {task: first_parting(actions) for task, actions in by_task.items()}
        return {task: frame for task, frame in partings.items()
                if frame is not None and frame >= self.config.start_frames}

    # -- exact resume ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Where every slot is (after the last batch served) and where the queue stands."""
        return {'pass_index': self.pass_index, 'position': self.position,
                'slots': [[s.episode, s.frame, s.end, s.lead_in] for s in self.slots],
                'start_draws': self.start_draws}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if len(state['slots']) != len(self.slots):
            raise StreamError(f'the saved stream has {len(state["slots"])} slots, this one '
                              f'{len(self.slots)}: resume with the same batch_size and ranks')
        self.pass_index = state['pass_index']
        self.position = state['position']
        self.start_draws = state.get('start_draws', 0)
        self.queue = self._queue(self.pass_index)
        for slot, saved in zip(self.slots, state['slots']):
            # [episode, frame] from before staggered lead-ins: a whole episode, no lead-in.
            episode, frame, end, lead_in = (*saved, None, 0) if len(saved) == 2 else saved
            slot.lead_in = lead_in
            if episode < 0:
                slot.data = None
                continue
            self._load(slot, episode, frame, end=end)

    @property
    def rows(self) -> int:
        """Rows per batch: the slots, then the start slots."""
        return len(self.slots)

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)
