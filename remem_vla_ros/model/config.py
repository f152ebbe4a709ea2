# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""ReMem-VLA configuration: one frozen dataclass per component and the named presets.

Standard library only, so a CLI can validate a config (and answer ``--help``) without torch.
Every dataclass validates itself in ``__post_init__`` with a message that says how to fix it, and
round-trips through plain dicts (``to_dict`` / ``from_dict``) for config.json and YAML presets.
"""
from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
from dataclasses import dataclass, field
from typing import Any, ClassVar

LEVELS = ('none', 'frame', 'chunk', 'dual')
PROPAGATIONS = ('ema_state', 'ema_anchor')
BACKBONE_KINDS = ('tiny', 'qwen3vl')
# Shapes a randomly initialised Qwen3-VL can take when no weights are given (tests, benchmarks).
QWEN_RANDOM_SHAPES = ('tiny', '2b')


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the field and the fix."""


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ConfigError(message)


@dataclass(frozen=True)
class BackboneConfig:
    """The frozen vision-language model that reads images, instruction and queries."""

    kind: str = 'tiny'
    # tiny: a small ViT + causal transformer with a seeded, deterministic, frozen init.
    width: int = 64                 # D, hidden size seen by the queries
    layers: int = 2                 # causal transformer layers (tiny)
    vision_layers: int = 2          # ViT layers (tiny)
    heads: int = 4
    patch_size: int = 16            # tiny ViT patch; Qwen3-VL's is fixed at 16 by its weights
    max_instruction_bytes: int = 128  # tiny: byte-level instruction, left padded to this
    seed: int = 0                   # seeded init of tiny / random Qwen3-VL weights
    # qwen3vl: weights from a local directory or hub id (from_pretrained); None = random init of
    # the shape named by random_shape (the same code path, offline; used by tests and benchmarks).
    # tiny: a directory from `remem-vla pretrain-backbone`; None = the seeded random init.
    pretrained: str | None = None
    random_shape: str = 'tiny'
    dtype: str = 'auto'             # 'auto' = bfloat16 on CUDA, float32 on CPU
    # The prompt does not depend on anything learnable, so it runs under no_grad into a KV cache
    # and only the query block runs with gradients (exact; see backbones/).
    prompt_cache: bool = True
    # The fields a tiny backbone's weights and features do not depend on: where the weights are
    # read from, the dtype and the prompt shortcut (exact). Every other field, a new one too,
    # counts as making them: a pretrained backbone is reused only where all of those agree.
    NOT_IN_WEIGHTS: ClassVar[tuple[str, ...]] = ('pretrained', 'random_shape', 'dtype',
                                                 'prompt_cache')

    def weight_fields(self) -> dict[str, Any]:
        """The fields a pretrained tiny backbone's weights and features depend on, with their
        values (test_backbones checks each one kept changes them and each one left out not)."""
        return {k: v for k, v in dataclasses.asdict(self).items()
                if k not in self.NOT_IN_WEIGHTS}

    def __post_init__(self) -> None:
        _check(self.kind in BACKBONE_KINDS,
               f'backbone.kind must be one of {BACKBONE_KINDS}, got {self.kind!r}')
        _check(self.width >= 8 and self.width % self.heads == 0,
               f'backbone.width ({self.width}) must be >= 8 and divisible by backbone.heads '
               f'({self.heads})')
        _check(self.layers >= 1 and self.vision_layers >= 1,
               'backbone.layers and backbone.vision_layers must be >= 1')
        _check(self.max_instruction_bytes >= 1, 'backbone.max_instruction_bytes must be >= 1')
        _check(self.random_shape in QWEN_RANDOM_SHAPES,
               f'backbone.random_shape must be one of {QWEN_RANDOM_SHAPES}, got '
               f'{self.random_shape!r}')
        _check(self.dtype in ('auto', 'float32', 'bfloat16', 'float16'),
               f'backbone.dtype must be auto, float32, bfloat16 or float16, got {self.dtype!r}')

    @property
    def identity(self) -> str:
        """What names the frozen weights: the pretrained id, or the seeded random init."""
        if self.kind == 'qwen3vl' and self.pretrained:
            return f'qwen3vl:{self.pretrained}'
        if self.kind == 'qwen3vl':
            return f'qwen3vl:random-{self.random_shape}:seed{self.seed}'
        if self.pretrained:
            return f'tiny:pretrained:{self.pretrained.rstrip("/").rsplit("/", 1)[-1]}'
        return f'tiny:seed{self.seed}'


@dataclass(frozen=True)
class QueryConfig:
    """The learnable query sets appended after the prompt, besides the memory queries."""

    num_action: int = 8             # N_a, read by the action head
    num_hindsight: int = 8          # N_i, read by the image (POP) head

    def __post_init__(self) -> None:
        _check(self.num_action >= 1, 'queries.num_action must be >= 1')
        _check(self.num_hindsight >= 0, 'queries.num_hindsight must be >= 0')


@dataclass(frozen=True)
class MemoryConfig:
    """Memory queries: how many, at which levels, and how they propagate (memory.py)."""

    width: int                      # D, the backbone's hidden size
    num_queries: int = 128          # total memory queries, constant across levels
    levels: str = 'dual'
    propagation: str = 'ema_state'
    frame_beta: float = 0.5         # b_f
    chunk_beta: float = 0.5         # b_c
    chunk_interval: int = 30        # k, frames between chunk-level updates
    # A fixed, non-learned factor on the fed-back Qt. The backbone's last hidden state comes after
    # a final RMSNorm and can be orders of magnitude larger than the embedding rows the queries
    # live among (policy.memory_norms() measures both); 1.0 feeds Qt back unchanged, as the paper.
    feedback_scale: float = 1.0

    def __post_init__(self) -> None:
        _check(self.levels in LEVELS, f'memory.levels must be one of {LEVELS}, got '
               f'{self.levels!r}')
        _check(self.propagation in PROPAGATIONS,
               f'memory.propagation must be one of {PROPAGATIONS}, got {self.propagation!r}')
        for name in ('frame_beta', 'chunk_beta'):
            _check(0.0 <= getattr(self, name) <= 1.0,
                   f'memory.{name} must be in [0, 1], got {getattr(self, name)}')
        _check(self.chunk_interval >= 1,
               f'memory.chunk_interval must be >= 1, got {self.chunk_interval}')
        _check(self.num_queries >= (2 if self.levels == 'dual' else 1) and self.width >= 1,
               f'memory.num_queries must be >= 2 for dual (>= 1 otherwise), got '
               f'{self.num_queries}')
        _check(self.feedback_scale > 0, 'memory.feedback_scale must be > 0')

    @property
    def num_frame(self) -> int:
        """N_f; for ``none`` the plain queries are counted here."""
        return {'none': self.num_queries, 'frame': self.num_queries, 'chunk': 0,
                'dual': self.num_queries // 2}[self.levels]

    @property
    def num_chunk(self) -> int:
        """N_c."""
        return self.num_queries - self.num_frame


INPUT_NORMS = ('none', 'running')     # ConnectorConfig.input_norm


@dataclass(frozen=True)
class ConnectorConfig:
    """Bidirectional transformer over [H_a, H_i, Qt_f, Qt_c]."""

    width: int = 64
    layers: int = 2
    heads: int = 4
    # Also read the memory states fed this tick, Q_f(t) and Q_c(t), as tokens of their own.
    # Not the paper's (its connector reads the backbone's rows only): in closed loop the chunk
    # memory state still names the start pad where the backbone's rows at it, mixed with the
    # policy's own frames, no longer do (`remem-vla probe --closed-loop`, BENCHMARKS.md
    # twenty-first attempt). It did not lift the closed loop there (29 of 60 against 28). The
    # states stay detached: the recurrence is unchanged.
    read_memory_state: bool = False
    # How the backbone's rows are scaled before the connector reads them. Not the paper's
    # (its connector reads Qwen3-VL's rows as they come). 'none': as they come. 'running':
    # each query position's feature standardised by running statistics of the training
    # batches (Connector). Why: the tiny frozen backbone's rows are nearly one constant vector
    # (mean pairwise cosine 0.988), and what they carry about an episode is a sliver on top:
    # the visual cue differs between classes by 0.3 % of the rows' norm at the chunk-memory
    # queries, the spatial start pad by 1.7 %. Per-token LayerNorm keeps the constant vector,
    # so the cue stays a sliver through the connector (1 % of the action head's condition,
    # whose chunk then ignores it). Standardising removes the constant vector, yet in a trained
    # policy the cue stayed 0.8 % of the condition and visual scored 7 % against 10 %: the
    # statistics span whole episodes, over which the rows vary far more than between cues
    # (BENCHMARKS.md, twenty-fourth attempt).
    input_norm: str = 'none'

    def __post_init__(self) -> None:
        _check(self.width % self.heads == 0,
               f'connector.width ({self.width}) must be divisible by connector.heads '
               f'({self.heads})')
        _check(self.layers >= 1, 'connector.layers must be >= 1')
        _check(self.input_norm in INPUT_NORMS,
               f'connector.input_norm must be one of {list(INPUT_NORMS)}, got '
               f'{self.input_norm!r}')


@dataclass(frozen=True)
class ActionHeadConfig:
    """Epsilon-prediction DDPM over action chunks, sampled with DDIM."""

    chunk_size: int = 30            # K actions per chunk
    width: int = 64
    layers: int = 2
    heads: int = 4
    train_steps: int = 100          # DDPM timesteps
    schedule: str = 'squaredcos_cap_v2'
    sample_steps: int = 20          # DDIM steps at inference
    # Noise draws per training sample: the DDPM loss is averaged over this many (timestep,
    # noise) pairs for each observation. The backbone and connector run once; only this head
    # runs n times. 1 is plain DDPM; more gives the head many times the training signal per
    # step when the batch is small (8 slots on a CPU).
    noise_samples: int = 1
    # What the denoiser outputs: 'epsilon' (the noise, DDPM's usual target) or 'sample' (the
    # clean chunk x0; the loss is then on x0). With epsilon the loss at high noise barely
    # depends on x0, so a small model trained briefly learns to denoise without learning
    # what the observation says the chunk should be (measured: samples spread 0.2 rad around
    # the dataset's mean whatever the state); 'sample' puts the observation in every timestep.
    prediction: str = 'epsilon'

    def __post_init__(self) -> None:
        _check(self.chunk_size >= 1, 'action_head.chunk_size must be >= 1')
        _check(self.width % self.heads == 0,
               f'action_head.width ({self.width}) must be divisible by action_head.heads')
        _check(self.schedule in ('squaredcos_cap_v2', 'linear'),
               f'action_head.schedule must be squaredcos_cap_v2 or linear, got '
               f'{self.schedule!r}')
        _check(self.noise_samples >= 1, 'action_head.noise_samples must be >= 1')
        _check(self.prediction in ('epsilon', 'sample'),
               f"action_head.prediction must be 'epsilon' or 'sample', got {self.prediction!r}")
        _check(self.fits_ddim_steps(self.sample_steps),
               f'action_head.sample_steps must be in [1, train_steps={self.train_steps}], got '
               f'{self.sample_steps}')

    def fits_ddim_steps(self, steps: int) -> bool:
        """DDIM can take ``steps`` over this head's DDPM timesteps: more would make its stride
        0 (every step at t = 0). The one rule for sample_steps, policy_node's ddim_steps and
        the CLI's --ddim-steps."""
        return 1 <= steps <= self.train_steps


@dataclass(frozen=True)
class ImageHeadConfig:
    """Past Observation Prediction: a ViT-style patch decoder from the hindsight features."""

    enabled: bool = True
    camera: str = 'third_person'    # which view is reconstructed
    target: str = 'first'           # 'first': the episode's first frame; 'past:M': frame t - M
    image_size: int = 32            # reconstruction resolution (square)
    patch_size: int = 8
    width: int = 64
    layers: int = 2
    heads: int = 4
    loss_weight: float = 0.5        # lambda_img

    def __post_init__(self) -> None:
        _check(self.target == 'first' or (self.target.startswith('past:')
                                          and self.target[5:].isdigit()),
               f"image_head.target must be 'first' or 'past:M', got {self.target!r}")
        _check(self.image_size % self.patch_size == 0,
               f'image_head.image_size ({self.image_size}) must be a multiple of '
               f'image_head.patch_size ({self.patch_size})')
        _check(self.width % self.heads == 0, 'image_head.width must be divisible by heads')
        _check(self.loss_weight >= 0, 'image_head.loss_weight must be >= 0')


ACTION_FRAMES = ('absolute', 'relative')


@dataclass(frozen=True)
class PolicyConfig:
    """The whole ReMem-VLA model and the interface it was trained for."""

    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    queries: QueryConfig = field(default_factory=QueryConfig)
    memory: MemoryConfig = field(default_factory=lambda: MemoryConfig(width=64, num_queries=32))
    connector: ConnectorConfig = field(default_factory=ConnectorConfig)
    action_head: ActionHeadConfig = field(default_factory=ActionHeadConfig)
    image_head: ImageHeadConfig = field(default_factory=ImageHeadConfig)
    camera_names: tuple[str, ...] = ('wrist', 'third_person')
    image_size: int = 64            # every view is resized to image_size x image_size
    action_dim: int = 7             # 6 absolute joint positions + binary gripper
    use_state: bool = False         # proprioception (observation.state) as an extra input
    state_dim: int = 7
    # With use_state, whether the state also conditions the action head (True), or only
    # shifts the relative frame (False): the head then sees images, instruction and memory
    # alone, and cannot copy where the arm is heading from the joints (the copycat shortcut
    # of behaviour cloning with proprioception).
    state_input: bool = True
    # What the diffusion head models for the joints: 'absolute' positions, or 'relative' to
    # the current joint state (chunk minus state, normalised per chunk step). The chunk it
    # outputs is absolute joint positions either way; the gripper stays absolute.
    action_frame: str = 'absolute'

    def __post_init__(self) -> None:
        _check(len(self.camera_names) >= 1 and len(set(self.camera_names)) == len(
            self.camera_names), f'camera_names must be unique and non-empty, got '
            f'{self.camera_names}')
        _check(self.memory.width == self.backbone.width or self.backbone.kind == 'qwen3vl',
               f'memory.width ({self.memory.width}) must equal backbone.width '
               f'({self.backbone.width})')
        _check(not self.image_head.enabled or self.queries.num_hindsight >= 1,
               'image_head.enabled needs queries.num_hindsight >= 1')
        _check(not self.image_head.enabled or self.image_head.camera in self.camera_names,
               f'image_head.camera {self.image_head.camera!r} is not one of camera_names '
               f'{self.camera_names}')
        _check(self.image_size >= self.backbone.patch_size
               and self.image_size % (2 * self.backbone.patch_size) == 0,
               f'image_size ({self.image_size}) must be a multiple of '
               f'{2 * self.backbone.patch_size} (patch {self.backbone.patch_size} x merge 2)')
        _check(self.action_dim >= 1 and self.state_dim >= 1, 'action_dim, state_dim must be >= 1')
        _check(self.action_frame in ACTION_FRAMES, f'action_frame must be one of '
               f'{ACTION_FRAMES}, got {self.action_frame!r}')
        _check(self.action_frame == 'absolute' or (
            self.use_state and self.state_dim >= self.relative_joints >= 1),
            f"action_frame 'relative' needs use_state and state_dim >= {self.relative_joints} "
            '(the joints come first in both state and action)')

    @property
    def state_conditions(self) -> bool:
        """The state is an input of the action head (not only the relative frame's shift)."""
        return self.use_state and self.state_input

    @property
    def relative_joints(self) -> int:
        """Leading action dimensions that are joints (all but the gripper, the last)."""
        return self.action_dim - 1

    @property
    def shifted_joints(self) -> int:
        """Leading action dimensions the action frame measures from the joint state:
        relative_joints in the 'relative' frame, 0 in the 'absolute'."""
        return self.relative_joints if self.action_frame == 'relative' else 0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PolicyConfig:
        """Build from a (possibly partial) nested dict; unknown keys are an error."""
        return _from_dict(cls, data, '')

    def replace(self, **dotted: Any) -> PolicyConfig:
        """A copy with dotted-key overrides, e.g. ``replace(**{'memory.levels': 'frame'})``."""
        data = self.to_dict()
        for key, value in dotted.items():
            node = data
            *parents, leaf = key.split('.')
            for part in parents:
                _check(isinstance(node.get(part), dict), f'unknown config key {key!r}')
                node = node[part]
            _check(leaf in node, f'unknown config key {key!r}{_suggest(leaf, node)}')
            node[leaf] = value
        return PolicyConfig.from_dict(data)

    def hash(self) -> str:
        """A short stable hash of the whole config (checkpoint identity)."""
        return config_hash(self.to_dict())


def config_hash(data: dict[str, Any]) -> str:
    """The hash of a config as a dict. A checkpoint is checked against the dict it stored, so
    a field added to the config later (with its default) keeps older checkpoints loadable."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def _suggest(name: str, options: Any) -> str:
    close = difflib.get_close_matches(name, list(options), n=1)
    return f' (did you mean {close[0]!r}?)' if close else ''


def _from_dict(cls: type, data: dict[str, Any], prefix: str) -> Any:
    _check(isinstance(data, dict), f'{prefix or "config"} must be a mapping, got {data!r}')
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        _check(key in fields, f'unknown config key {prefix + key!r}{_suggest(key, fields)}')
        sub = _NESTED.get((cls, key))
        if sub is not None:
            value = _from_dict(sub, value, f'{prefix}{key}.')
        elif key == 'camera_names':
            value = tuple(value)
        kwargs[key] = value
    if cls is PolicyConfig and 'memory' not in kwargs:
        width = kwargs.get('backbone', BackboneConfig()).width
        kwargs['memory'] = MemoryConfig(width=width, num_queries=32)
    try:
        return cls(**kwargs)
    except TypeError as error:
        raise ConfigError(f'{prefix or "config"}: {error}') from None


_NESTED = {(PolicyConfig, 'backbone'): BackboneConfig, (PolicyConfig, 'queries'): QueryConfig,
           (PolicyConfig, 'memory'): MemoryConfig, (PolicyConfig, 'connector'): ConnectorConfig,
           (PolicyConfig, 'action_head'): ActionHeadConfig,
           (PolicyConfig, 'image_head'): ImageHeadConfig}


def _qwen3vl_2b() -> PolicyConfig:
    # The paper's numbers (section 4.1): b_f = b_c = 0.5, 64 frame + 64 chunk memory queries,
    # 30-step chunks, chunk interval 30, a 12-layer connector, DDIM 20, lambda_img 0.5, two
    # 256x256 views (each 64 visual tokens after Qwen3-VL's 2x2 merge, no resize).
    # Not given by the paper, our choices: 32 action queries (about one per action step, as
    # action-query VLAs use) and 64 hindsight queries (one per 4x4-patch group of the 256-patch
    # reconstruction); connector/head width 1024 with 16 heads (half the LLM width, so the
    # trainable part stays about 0.3 B next to the 2 B frozen backbone); a 4-layer denoiser.
    width = 2048
    return PolicyConfig(
        backbone=BackboneConfig(kind='qwen3vl', width=width, heads=16, patch_size=16,
                                pretrained='Qwen/Qwen3-VL-2B-Instruct'),
        queries=QueryConfig(num_action=32, num_hindsight=64),
        memory=MemoryConfig(width=width, num_queries=128, levels='dual', frame_beta=0.5,
                            chunk_beta=0.5, chunk_interval=30),
        connector=ConnectorConfig(width=1024, layers=12, heads=16),
        action_head=ActionHeadConfig(chunk_size=30, width=1024, layers=4, heads=16,
                                     sample_steps=20),
        image_head=ImageHeadConfig(image_size=256, patch_size=16, width=1024, layers=4,
                                   heads=16, loss_weight=0.5),
        image_size=256)


def _tiny() -> PolicyConfig:
    # CPU-sized: a few ms per tick on 2 cores, so tests, the simulated benchmark and the demo run
    # here. Memory semantics (b, k, levels, chunk 30) are the paper's; only sizes shrink: 64x64
    # views (16 visual tokens each), width 64, 2+2 frozen layers, 16 + 16 memory queries.
    return PolicyConfig(
        backbone=BackboneConfig(kind='tiny', width=64, layers=2, vision_layers=2, heads=4,
                                patch_size=16),
        queries=QueryConfig(num_action=8, num_hindsight=8),
        memory=MemoryConfig(width=64, num_queries=32, levels='dual', frame_beta=0.5,
                            chunk_beta=0.5, chunk_interval=30),
        connector=ConnectorConfig(width=64, layers=2, heads=4),
        action_head=ActionHeadConfig(chunk_size=30, width=64, layers=2, heads=4, sample_steps=20),
        image_head=ImageHeadConfig(image_size=32, patch_size=8, width=64, layers=2, heads=4,
                                   loss_weight=0.5),
        image_size=64)


def _tiny_qwen3vl() -> PolicyConfig:
    # The qwen3vl code path on a tiny random Qwen3-VL (offline tests of the 2B path on CPU).
    return _tiny().replace(**{'backbone.kind': 'qwen3vl', 'backbone.pretrained': None,
                              'backbone.random_shape': 'tiny'})


PRESETS = {'qwen3vl-2b': _qwen3vl_2b, 'tiny': _tiny, 'tiny-qwen3vl': _tiny_qwen3vl}


def preset(name: str) -> PolicyConfig:
    """The named preset; an unknown name suggests the closest one."""
    if name not in PRESETS:
        raise ConfigError(f'unknown model preset {name!r}{_suggest(name, PRESETS)}; '
                          f'choose one of {sorted(PRESETS)}')
    return PRESETS[name]()
