# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Per-tick inference latency and training-step time of a model preset; prints one JSON object.

A tick is what policy_node runs at 10 Hz: two uint8 views at camera resolution (256x256) ->
resize -> backbone -> memory step -> connector -> DDIM chunk (+ the POP image when asked). The
split times come from the same ticks (forward hooks; CUDA synchronised around each part). The
training step (compute_loss + backward + AdamW) is timed on the same inputs with the prompt KV
cache on and off; its ratio is the point, since both run in the same process.
"""
from __future__ import annotations

import json
import platform
import time
from collections import defaultdict
from collections.abc import Callable

import torch

from remem_vla_ros.model.config import PolicyConfig, preset
from remem_vla_ros.model.policy import ReMemVLA


def _sync(device: torch.device) -> None:
    if device.type == 'cuda':
        torch.cuda.synchronize(device)


def _percentiles(values: list[float]) -> dict[str, float]:
    ordered = sorted(values)

    def at(q: float) -> float:
        return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]

    return {'p50': round(at(0.5), 3), 'p99': round(at(0.99), 3),
            'mean': round(sum(ordered) / len(ordered), 3)}


class _PartTimer:
    """Wall time per named part of the tick, via forward hooks / wrapped calls."""

    def __init__(self, device: torch.device) -> None:
        self.device = device
        self.times: dict[str, list[float]] = defaultdict(list)
        self._start: dict[str, float] = {}

    def hook(self, module: torch.nn.Module, name: str) -> None:
        def before(*_):
            _sync(self.device)
            self._start[name] = time.perf_counter()

        def after(*_):
            _sync(self.device)
            self.times[name].append((time.perf_counter() - self._start[name]) * 1e3)

        module.register_forward_pre_hook(before)
        module.register_forward_hook(after)

    def wrap(self, fn: Callable, name: str) -> Callable:
        def timed(*args, **kwargs):
            _sync(self.device)
            start = time.perf_counter()
            out = fn(*args, **kwargs)
            _sync(self.device)
            self.times[name].append((time.perf_counter() - start) * 1e3)
            return out
        return timed


def _observation(config: PolicyConfig, batch: int, camera_size: int, device: torch.device,
                 seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    V = len(config.camera_names)
    images = torch.randint(0, 256, (batch, V, camera_size, camera_size, 3), dtype=torch.uint8,
                           generator=g)
    return {'images': images.to(device), 'instructions': ['put the block back'] * batch,
            'state': torch.zeros(batch, config.state_dim, device=device)}


def measure_ticks(policy: ReMemVLA, ticks: int, warmup: int, camera_size: int,
                  device: torch.device, pop: bool) -> dict:
    timer = _PartTimer(device)
    timer.hook(policy.backbone, 'backbone')
    timer.hook(policy.connector, 'connector')
    if policy.image_head is not None:
        timer.hook(policy.image_head, 'image_head')
    policy.action_head.sample = timer.wrap(policy.action_head.sample, 'ddim')
    observation = _observation(policy.config, 1, camera_size, device)
    memory = policy.initial_memory(1)
    generator = torch.Generator(device=device).manual_seed(0)
    totals = []
    for i in range(warmup + ticks):
        if i == warmup:
            timer.times.clear()
        _sync(device)
        start = time.perf_counter()
        _, memory, _ = policy.sample_actions(observation, memory, generator, return_pop=pop)
        _sync(device)
        if i >= warmup:
            totals.append((time.perf_counter() - start) * 1e3)
    del policy.action_head.sample
    parts = {name: _percentiles(values)['p50'] for name, values in timer.times.items()}
    return {'tick_ms': _percentiles(totals), 'parts_ms_p50': parts}


def measure_training(config: PolicyConfig, state: dict, batch_size: int, steps: int,
                     camera_size: int, device: torch.device) -> dict:
    """Training-step time with the prompt KV cache and with the full pass, same weights.

    The two variants alternate step by step, so drift of a noisy machine hits both alike.
    """
    variants = {}
    for cached in (True, False):
        policy = ReMemVLA(config.replace(**{'backbone.prompt_cache': cached})).to(device)
        policy.load_state_dict(state)
        policy.train()
        variants['kv_cache' if cached else 'full_pass'] = {
            'policy': policy, 'times': [], 'memory': policy.initial_memory(batch_size),
            'optimizer': torch.optim.AdamW(policy.trainable_parameters(), lr=1e-5)}
    batch = _observation(config, batch_size, camera_size, device)
    batch['actions'] = torch.zeros(batch_size, config.action_head.chunk_size,
                                   config.action_dim, device=device)
    batch['pop_target'] = batch['images'][:, 0]
    for i in range(steps + 2):
        for v in variants.values():
            _sync(device)
            start = time.perf_counter()
            losses, v['memory'] = v['policy'].compute_loss(batch, v['memory'])
            v['optimizer'].zero_grad(set_to_none=True)
            losses['loss'].backward()
            v['optimizer'].step()
            _sync(device)
            if i >= 2:
                v['times'].append((time.perf_counter() - start) * 1e3)
    result = {name: _percentiles(v['times'])['p50'] for name, v in variants.items()}
    result['full_over_kv_cache'] = round(result['full_pass'] / result['kv_cache'], 3)
    return result


def run(preset_name: str = 'tiny', ticks: int = 100, warmup: int = 10, device: str = 'cpu',
        random_weights: bool = False, train_batch: int = 8, train_steps: int = 30,
        camera_size: int = 256, pop: bool = True) -> int:
    dev = torch.device(device)
    config = preset(preset_name)
    if random_weights and config.backbone.kind == 'qwen3vl':
        config = config.replace(**{'backbone.pretrained': None, 'backbone.random_shape': '2b'})
    torch.manual_seed(0)
    started = time.perf_counter()
    with torch.device(dev):
        policy = ReMemVLA(config)
    policy.to(dev).eval()
    build_s = time.perf_counter() - started
    counts = policy.parameter_counts()
    norms = policy.memory_norms(_observation(config, 1, camera_size, dev))
    ticks_result = measure_ticks(policy, ticks, warmup, camera_size, dev, pop)
    training = (measure_training(config, policy.state_dict(), train_batch, train_steps,
                                 camera_size, dev) if train_steps > 0 else None)
    result = {
        'benchmark': 'model',
        'preset': preset_name,
        'backbone': config.backbone.identity,
        'device': torch.cuda.get_device_name(dev) if dev.type == 'cuda' else platform.processor()
        or platform.machine(),
        'torch_threads': torch.get_num_threads(),
        'backbone_dtype': str(next(policy.backbone.parameters()).dtype),
        'camera_size': camera_size,
        'tick_ms_p50': ticks_result['tick_ms']['p50'],
        'tick_ms_p99': ticks_result['tick_ms']['p99'],
        'tick_hz_p50': round(1e3 / ticks_result['tick_ms']['p50'], 1),
        'tick_parts_ms_p50': ticks_result['parts_ms_p50'],
        'ddim_steps': config.action_head.sample_steps,
        'parameters': counts,
        'memory_norms': {k: round(v, 4) for k, v in norms.items()},
        'train_step_ms_p50': training,
        'train_batch': train_batch,
        'build_s': round(build_s, 1),
    }
    print(json.dumps(result, indent=2))
    return 0
