# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Takeover demos (gen-demos --takeover): a policy drives until the steps before the memory
decision are done, then the expert finishes from where the arm is; a failed takeover writes no
bag; bad flags are refused before any work."""
import json

import numpy as np
import pytest

from remem_vla_ros.bag.converter import convert
from remem_vla_ros.bag.profile import load_profile
from remem_vla_ros.cli.main import main
from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.sim import evaluation
from remem_vla_ros.sim.evaluation import run_episode
from remem_vla_ros.sim.fast_demos import record_demos, TakeoverSource
from remem_vla_ros.sim.takeover import Takeover
from remem_vla_ros.sim.tasks import make_episode
from remem_vla_ros.sim.tasks.spatial import PAD_XY, spatial_plan
from remem_vla_ros.sim.ur5_kinematics import UR5Kinematics

SEED = 5                 # any seed: the start pad is given


def wrong_return(start: str, wrong: str, kinematics: UR5Kinematics):
    """A 'policy' that does every step right but returns the block to the ``wrong`` pad: the
    expert's chunks of that plan, as a checkpoint's would come."""
    plan = make_episode('spatial', SEED, start_pad=start)
    plan.waypoints = spatial_plan(start, wrong)
    return evaluation._ExpertChunks(plan, kinematics)


def test_spatial_finish_waits_for_the_press_then_goes_to_the_start_pad():
    episode = make_episode('spatial', SEED, start_pad='left')
    spec, tip = episode.spec, np.array([0.38, 0.22, 0.01])
    assert spec.finish(episode, tip) is None          # nothing done yet
    episode.info['visited_centre'] = True
    assert spec.finish(episode, tip) is None          # the button not pressed
    episode.world.button('button').presses = 1
    episode.world.block('block').xy = np.array([0.38, 0.01])
    plan = spec.finish(episode, tip)
    assert plan[0].tip == (0.38, 0.22, 0.15) and not plan[0].closed     # up first, open
    grasp = next(w for w in plan if w.closed)
    assert grasp.tip[:2] == pytest.approx((0.38, 0.01))       # picks it where it lies
    assert plan[-1].tip[:2] == PAD_XY['left'] and not plan[-1].closed
    episode.world.block('block').held = True                 # already carried: no pick
    held = spec.finish(episode, tip)
    assert held[0].closed and len(held) == len(plan) - 4
    up = spec.finish(episode, np.array([0.38, 0.0, 0.14]))   # at clearance: no lift
    assert len(up) == len(held) - 1 and up[0].tip[:2] == PAD_XY['left']
    assert up[0].seconds == pytest.approx(1.5, abs=0.1)      # from the centre, as the plan
    episode.world.block('block').held = False
    above = spec.finish(episode, np.array([0.39, 0.02, 0.15]))     # just above the block
    assert above[0].tip[:2] == pytest.approx((0.38, 0.01)) and above[0].seconds == 0.3
    from_button = spec.finish(episode, np.array([0.38, 0.22, 0.15]))
    assert from_button[0].seconds == pytest.approx(1.5, abs=0.1)


def test_the_expert_takes_over_a_wrong_return_and_puts_the_block_back():
    kinematics = UR5Kinematics()
    options = {'start_pad': 'left'}
    alone = run_episode('spatial', SEED, 'checkpoint', options,
                        wrong_return('left', 'right', kinematics), kinematics)
    assert alone.cause == 'block not back on the left pad: on the right pad'
    taken = run_episode('spatial', SEED, 'takeover', options,
                        wrong_return('left', 'right', kinematics), kinematics,
                        takeover=Takeover(max_delay_s=0.0))
    assert taken.success, taken.cause
    # With delay 0, once the tip is back up after the press: the button goes down 9.6 s into
    # the plan, and the tip reaches clearance again 1.2 s later.
    assert 10.3 < taken.taken_over_s < 11.2
    assert taken.duration_s < alone.duration_s + 10


def test_a_later_takeover_corrects_a_return_under_way():
    """A takeover 4 s after the press waits for the tip to come back up from the re-grasp
    (the plan grasps 4.2 s after the press and is up 0.8 s later): it finds the block in the
    gripper, never the tip halfway down, and the expert carries it to the right pad."""
    kinematics = UR5Kinematics()
    taken = run_episode('spatial', SEED, 'takeover', {'start_pad': 'middle'},
                        wrong_return('middle', 'left', kinematics), kinematics,
                        takeover=Takeover(max_delay_s=4.0, min_delay_s=4.0))
    assert taken.success, taken.cause
    assert 14.3 < taken.taken_over_s < 15.0
    with pytest.raises(ValueError, match='shortest takeover delay must be in'):
        Takeover(max_delay_s=1.0, min_delay_s=2.0)


def test_the_experts_first_tick_always_commands_the_gripper():
    """The policy's last gripper command may still be under way when the expert takes over
    (a close the finger joint does not show yet). Seed 300000+26 of the first takeover run
    failed so: the expert read 'open', sent nothing, and pushed the block with the closing
    gripper."""
    from remem_vla_ros.sim.mock_arm import MockArm, MockArmConfig
    from remem_vla_ros.sim.scene import Scene
    from remem_vla_ros.sim.takeover import TakeoverPolicy

    kinematics = UR5Kinematics()
    scene = Scene(kinematics, 'spatial', SEED, {'start_pad': 'left'})
    scene.episode.info['visited_centre'] = True
    scene.episode.world.button('button').presses = 1
    actor = TakeoverPolicy(wrong_return('left', 'right', kinematics), scene, 20.0, kinematics,
                           Takeover(0.0))
    state = MockArm(MockArmConfig()).step(0.0)           # finger open, as the joint reads
    actor.act(10.0, state)
    assert actor.taken_at == 10.0
    assert [kind for _, kind, _ in actor.in_flight] == ['trajectory', 'gripper']
    assert actor.in_flight[1][2] == [0.0]                # open, though it reads open
    actor.in_flight.clear()
    actor.act(10.1, state)
    assert [kind for _, kind, _ in actor.in_flight] == ['trajectory']    # then on change only


def test_takeover_demos_convert_and_a_failed_one_writes_no_bag(tmp_path):
    kinematics = UR5Kinematics()

    class Still(evaluation._ExpertChunks):
        """Holds the arm at home: never gets to the takeover."""

        def infer(self, images, state=None, want_pop=False):
            self.tick = 0
            return super().infer(images, state, want_pop)

    good = TakeoverSource(wrong_return('left', 'middle', kinematics), Takeover(1.0))
    results = record_demos('spatial', [SEED], tmp_path / 'good', {'start_pad': 'left'},
                           progress=False, image_format='png', takeover=good)
    assert results[0]['success'] and results[0]['bag'] == str(tmp_path / 'good/episode_0000')
    summary = json.loads((tmp_path / 'good/gen_demos.json').read_text())
    assert summary[0]['taken_over_s'] == results[0]['taken_over_s'] > 9
    convert([tmp_path / 'good'], tmp_path / 'ds', load_profile(), progress=False)
    ds = LeRobotDataset(tmp_path / 'ds')
    assert ds.num_episodes == 1
    assert abs(ds.episode_length(0) - 10 * results[0]['duration_s']) <= 2
    # The dataset's last state has the block's return: the arm above the left pad.
    _, action = ds.read_state_action(0)
    assert not np.allclose(action[-1, :6], action[0, :6], atol=0.1)
    # The frames before the takeover are marked as the policy's (no action loss), the rest
    # as the expert's: the bag's /intervention says who drove.
    expert = ds.read_episode(0).expert
    first = int(np.argmax(expert))
    assert not expert[:first].any() and expert[first:].all()
    assert abs(first - 10 * results[0]['taken_over_s']) <= 1

    still = TakeoverSource(Still(make_episode('spatial', SEED, start_pad='left'), kinematics))
    results = record_demos('spatial', [SEED], tmp_path / 'still', {'start_pad': 'left'},
                           progress=False, takeover=still)
    assert results[0]['bag'] is None and not results[0]['success']
    assert results[0]['taken_over_s'] is None
    assert not (tmp_path / 'still/episode_0000').exists()


@pytest.mark.parametrize('flags, message', [
    (['--takeover', 'checkpoints/tiny-memory-dual', '--mode', 'ros'], 'in --mode fast only'),
    (['--takeover', 'checkpoints/tiny-memory-dual', '--mode', 'fast', '--perturb-rate', '0.3'],
     'not perturbed'),
    (['--takeover', 'checkpoints/tiny-memory-dual', '--mode', 'fast', '--task', 'temporal'],
     'task temporal has no takeover plan; takeover demos exist for: spatial'),
    (['--mode', 'fast', '--execute-ticks', '15'], '--execute-ticks set(s) how --takeover'),
    (['--takeover', 'checkpoints/tiny-memory-dual', '--mode', 'fast', '--takeover-delay',
      '-1'], 'takeover delay must be in [0, 30] s, got -1'),
    (['--takeover', 'checkpoints/tiny-memory-dual', '--mode', 'fast', '--execute-ticks', '0'],
     '--execute-ticks must be >= 1'),
    (['--takeover', 'checkpoints/tiny-memory-dual', '--mode', 'fast', '--ddim-steps', '0'],
     '--ddim-steps must be in [1, '),
    (['--takeover', '/nonexistent', '--mode', 'fast'], 'cannot load --takeover /nonexistent'),
], ids=['ros', 'perturbed', 'task', 'no-takeover', 'delay', 'ticks', 'ddim', 'missing'])
def test_bad_takeover_flags_are_refused_before_any_work(flags, message, tmp_path, capsys):
    task = [] if '--task' in flags else ['--task', 'spatial']
    assert main(['gen-demos', *task, '--episodes', '1', '--out', str(tmp_path / 'bags'),
                 '--no-progress', *flags]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'bags').exists()


def test_a_checkpoint_drives_takeover_demos_from_the_cli(tmp_path, capsys):
    """The committed checkpoint brings the block to the centre and presses the button in
    every fast-mode episode (BENCHMARKS.md), so the expert takes over and the demo is kept."""
    out = tmp_path / 'bags'
    code = main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--seed', '300000',
                 '--mode', 'fast', '--image-format', 'png', '--takeover',
                 'checkpoints/tiny-memory-dual', '--execute-ticks', '15', '--ddim-steps', '5',
                 '--takeover-delay', '2', '--out', str(out), '--no-progress'])
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    row = json.loads((out / 'gen_demos.json').read_text())[0]
    assert code == 0 and report['takeover_demos'] == 1 and report['skipped'] == 0, row
    assert row['success'] and 9 < row['taken_over_s'] < 9.5 + 2 + 3
    assert (out / 'episode_0000' / 'instruction.txt').read_text().startswith('put the block')
