# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The checkpoint make demo runs: it loads, fits the simulated robot's cameras, joints and
rate, and runs a tick on the scene's frames."""
from pathlib import Path

import numpy as np

from remem_vla_ros.experiments.memory_demo import DEFAULT_CHECKPOINT
from remem_vla_ros.inference.runner import PolicyRunner
from remem_vla_ros.sim.scene import Scene
from remem_vla_ros.sim.tasks import HOME
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics, UR_JOINT_NAMES

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_checkpoint_drives_the_simulated_robot():
    path = ROOT / DEFAULT_CHECKPOINT
    assert (path / 'RECIPE.md').is_file(), 'the checkpoint must say how it was made'
    runner = PolicyRunner(path)
    runner.info.check_matches(camera_names=('wrist', 'third_person'),
                              joint_names=tuple(UR_JOINT_NAMES), action_dim=7, fps=10.0)
    scene = Scene(UR5Kinematics(), 'visual', 0)
    runner.reset(scene.episode.instruction)
    chunk = runner.infer(scene.frames(), np.append(HOME, 0.0)).chunk
    assert chunk.shape == (30, 7) and np.all(np.isfinite(chunk))
    # Its first target is near where the arm is: the closed loop can start from HOME.
    assert np.abs(chunk[0, :6] - HOME).max() < 0.3


def test_the_committed_checkpoint_remembers_what_it_saw():
    """It runs on a pretrained backbone: six ticks into a spatial episode its frame memory
    differs between the left and right start pads by 29 % of its norm (tiny-memory-dual: 18 %;
    the seeded-backbone checkpoint before it: 0.1 %, a fixed point whatever it saw)."""
    memories = []
    for pad in ('left', 'right'):
        runner = PolicyRunner(ROOT / DEFAULT_CHECKPOINT)
        assert runner.info.config.backbone.identity.startswith('tiny:pretrained:')
        scene = Scene(UR5Kinematics(), 'spatial', 0, {'start_pad': pad})
        runner.reset(scene.episode.instruction)
        for _ in range(6):
            runner.infer(scene.frames(), np.append(HOME, 0.0))
        memories.append(runner.memory.frame)
    assert float((memories[0] - memories[1]).norm() / memories[0].norm()) > 0.05


def test_the_committed_checkpoint_heads_for_the_block_on_every_pad():
    """From each start pad's first frame as the simulator renders it (what closed loop reads)
    its first chunk heads for that pad: joint 0 at the chunk's end within 0.05 rad of the
    expert's (the pads are 0.34-0.36 rad apart there; this checkpoint: within 0.008). A
    checkpoint trained on JPEG frames ended the middle pad's chunk 0.094 rad off, toward the
    right pad, and failed the first pick in 11 of 30 episodes (BENCHMARKS.md, tenth and
    eleventh attempts)."""
    from remem_vla_ros.experiments.pad_probe import expert_joint0

    runner = PolicyRunner(ROOT / DEFAULT_CHECKPOINT)
    end = runner.info.config.action_head.chunk_size - 1
    for pad in ('left', 'middle', 'right'):
        scene = Scene(UR5Kinematics(), 'spatial', 100_000, {'start_pad': pad})
        runner.reset(scene.episode.instruction)
        chunk = runner.infer(scene.frames(), np.append(HOME, 0.0)).chunk
        expert = expert_joint0(100_000, pad, end / runner.info.fps)
        assert abs(chunk[end, 0] - expert) < 0.05, (pad, chunk[end, 0], expert)


def test_the_committed_checkpoint_puts_the_block_back_on_each_pad():
    """Three closed-loop fast-mode episodes, one per start pad (middle, right, left at seeds
    100039-100041), the chunk schedule locked as `make demo` runs it: each is won, so the
    start pad crossed the task in memory (its RECIPE.md: 59 of 60 locked, 56 of 60 with the
    phase drawn; the same run at 16,000 steps won 34 of 60 locked, these three among them)."""
    from remem_vla_ros.sim.evaluation import evaluate
    from remem_vla_ros.sim.tasks import make_episode
    assert [make_episode('spatial', seed).info['start_pad']
            for seed in range(100_039, 100_042)] == ['middle', 'right', 'left']
    result = evaluate('spatial', 3, 'checkpoint', seed=100_039,
                      checkpoint=str(ROOT / DEFAULT_CHECKPOINT), progress=False,
                      execute_ticks=15, ddim_steps=5)
    assert result['success_rate'] == 1.0, [o['cause'] for o in result['outcomes']]


VISUAL_CHECKPOINT = ROOT / 'checkpoints' / 'tiny-memory-visual'


def test_the_committed_visual_checkpoint_touches_the_cued_block_after_the_light_is_off():
    """Three closed-loop fast-mode episodes, one per cue colour (green, yellow, red at seeds
    100009-100011), the block order fixed as it was trained: each is won, so the cue crossed
    the wait in memory (its RECIPE.md: 60 of 60; with no recurrent queries 2 of 60)."""
    from remem_vla_ros.sim.evaluation import evaluate
    from remem_vla_ros.sim.tasks import make_episode
    assert (VISUAL_CHECKPOINT / 'RECIPE.md').is_file(), 'the checkpoint must say how it was made'
    options = {'order': 'red,green,yellow'}
    assert [make_episode('visual', seed, **options).info['cue']
            for seed in range(100_009, 100_012)] == ['green', 'yellow', 'red']
    result = evaluate('visual', 3, 'checkpoint', seed=100_009, options=options,
                      checkpoint=str(VISUAL_CHECKPOINT), progress=False, execute_ticks=15,
                      ddim_steps=5)
    assert result['success_rate'] == 1.0, [o['cause'] for o in result['outcomes']]


SEQUENTIAL_CHECKPOINT = ROOT / 'checkpoints' / 'tiny-memory-sequential'
SEQUENTIAL_PAUSE2_CHECKPOINT = ROOT / 'checkpoints' / 'tiny-memory-sequential-pause2'


def _wins_three_sequential_episodes(checkpoint: Path, options: dict) -> None:
    """Closed-loop fast-mode episodes from seed 100009, one per first button (green, yellow,
    red), played with ``options``: the checkpoint must win all three."""
    from remem_vla_ros.sim.evaluation import evaluate
    from remem_vla_ros.sim.tasks import make_episode
    assert (checkpoint / 'RECIPE.md').is_file(), 'it must say how it was made'
    assert [make_episode('sequential', seed, **options).info['order']
            for seed in range(100_009, 100_012)] == ['green,yellow,red', 'yellow,green,red',
                                                      'red,yellow,green']
    result = evaluate('sequential', 3, 'checkpoint', seed=100_009, options=options,
                      checkpoint=str(checkpoint), progress=False, execute_ticks=15,
                      ddim_steps=5)
    assert result['success_rate'] == 1.0, [o['cause'] for o in result['outcomes']]


def test_the_committed_sequential_checkpoint_presses_the_buttons_in_the_instructed_order():
    """Three closed-loop fast-mode episodes with three different first buttons (seeds
    100009-100011): each is won, so memory told the policy which presses were done at READY,
    where the frame looks the same before every press (its RECIPE.md: 47 of 60; with no
    recurrent queries 0 of 60)."""
    _wins_three_sequential_episodes(SEQUENTIAL_CHECKPOINT, {})


def test_the_committed_sequential_checkpoint_counts_presses_across_2_s_rests():
    """The same three seeds with a 2 s rest at READY before each press, longer than the frame
    level's memory and shorter than a chunk interval: each is won (its RECIPE.md: 54 of 60;
    the frame level alone 0 of 60, the chunk level alone 20 of 60, and either alone loses all
    three of these, five of the six by pressing one button again)."""
    _wins_three_sequential_episodes(SEQUENTIAL_PAUSE2_CHECKPOINT, {'pause_s': 2.0})
