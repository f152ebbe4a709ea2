# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Pushed demos: the expert is knocked off its path and steers back; gen-demos records it."""
import json
import math

import numpy as np
import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.sim.evaluation import run_episode
from remem_vla_ros.sim.perturbation import Perturbation, Perturbations


@pytest.mark.parametrize('bad, message', [
    ({'rate_hz': -0.1}, 'perturbation rate'), ({'rate_hz': math.nan}, 'perturbation rate'),
    ({'size_rad': 0.15}, 'perturbation size'), ({'recover_s': 0.0}, 'recovery time'),
    ({'joints': (0, 6)}, 'joint indices'), ({'joints': ()}, 'joint indices')])
def test_bad_perturbations_are_refused(bad, message):
    with pytest.raises(ValueError, match=message):
        Perturbation(**bad)


def test_a_perturbation_moves_only_its_joints_and_decays():
    drawn = Perturbations(Perturbation(rate_hz=1000.0, recover_s=0.5), np.random.default_rng(0))
    assert not drawn.offset(0.0).any()                 # nothing before the first one
    drawn.tick(1.0, 0.1)                               # rate * dt > 1: certainly one
    size = drawn.sizes[0]
    assert size[:3].all() and not size[3:].any()        # base, shoulder, elbow only
    assert not drawn.offset(0.99).any()
    np.testing.assert_allclose(drawn.offset(1.0), size)
    np.testing.assert_allclose(drawn.offset(1.5), size * math.exp(-1.0))
    never = Perturbations(Perturbation(rate_hz=0.0), np.random.default_rng(0))
    for k in range(100):
        never.tick(k / 10, 0.1)
    assert never.times == []


class _OnePerturbation(Perturbations):
    """A single perturbation at a known time (the random draws are tested above)."""

    def __init__(self, at_s: float, size: np.ndarray) -> None:
        super().__init__(Perturbation(recover_s=0.5), np.random.default_rng(0))
        self.times, self.sizes = [at_s], [size]

    def tick(self, t: float, dt: float) -> None:
        pass


def _joints(perturbations):
    states = []
    outcome = run_episode('spatial', 0, 'expert', perturbations=perturbations,
                          observer=lambda t, state, scene: states.append(
                              (t, np.asarray(state.positions[:6], dtype=float))))
    return outcome, states


def test_the_perturbed_expert_leaves_its_path_comes_back_and_still_succeeds():
    clean, plain = _joints(None)
    size = np.array([0.03, -0.03, 0.03, 0.0, 0.0, 0.0])
    perturbed, states = _joints(_OnePerturbation(2.0, size))
    assert clean.success and perturbed.success
    deviation = {round(t, 3): q - q0 for (t, q), (_, q0) in zip(states, plain)}
    before, after, later = deviation[1.6], deviation[2.4], deviation[6.0]
    assert np.abs(before).max() < 1e-9                  # identical until the perturbation
    # 0.4 s after it the arm is off by about size * exp(-0.4 / 0.5), in its direction.
    np.testing.assert_allclose(after[:3], size[:3] * math.exp(-0.8), atol=0.006)
    assert np.abs(later).max() < 1e-3                   # back on the path (8 time constants)


def test_perturbations_are_for_the_expert_only():
    with pytest.raises(ValueError, match='expert'):
        run_episode('spatial', 0, 'expert-chunks', perturbations=_OnePerturbation(1.0, np.zeros(6)))


def test_gen_demos_records_perturbed_demos_that_differ_from_plain_ones(tmp_path, capsys):
    from remem_vla_ros.bag.converter import convert
    from remem_vla_ros.bag.profile import load_profile
    from remem_vla_ros.data.dataset import LeRobotDataset

    common = ['gen-demos', '--task', 'spatial', '--episodes', '1', '--mode', 'fast',
              '--no-progress']
    assert main([*common, '--out', str(tmp_path / 'plain')]) == 0
    assert main([*common, '--out', str(tmp_path / 'perturbed'), '--perturb-rate', '1',
                 '--perturb-size', '0.02']) == 0
    summary = json.loads((tmp_path / 'perturbed/gen_demos.json').read_text())[0]
    assert summary['success'] and summary['perturbations'] >= 1 and summary['attempts'] >= 1
    actions = []
    for name in ('plain', 'perturbed'):
        convert([tmp_path / name], tmp_path / f'{name}-ds', load_profile(), progress=False)
        actions.append(LeRobotDataset(tmp_path / f'{name}-ds').read_state_action(0)[1])
    steps = min(len(a) for a in actions)
    gap = np.abs(actions[0][:steps, :3] - actions[1][:steps, :3]).max()
    assert 0.005 < gap < 0.2                            # perturbed, by about the size


def test_an_expert_perturbed_too_hard_is_retried_then_reported(tmp_path, capsys):
    assert main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--mode', 'fast',
                 '--out', str(tmp_path / 'bags'), '--perturb-rate', '5', '--perturb-size', '0.1',
                 '--no-progress']) == 1
    summary = json.loads((tmp_path / 'bags/gen_demos.json').read_text())[0]
    assert not summary['success'] and summary['attempts'] == 5 and summary['cause']


@pytest.mark.parametrize('flags, message', [
    (['--perturb-rate', '-1', '--mode', 'fast'], 'perturbation rate must be >= 0'),
    (['--perturb-size', '0.02'], 'needs --mode fast')])                 # ros is the default
def test_bad_perturb_flags_are_refused_before_anything_is_recorded(tmp_path, capsys, flags,
                                                                 message):
    out = tmp_path / 'bags'
    assert main(['gen-demos', '--task', 'spatial', '--episodes', '1', '--out', str(out),
                 *flags]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
