# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Balanced seeds take turns over the answers memory must give (demos, make demo)."""
import collections

import pytest

from remem_vla_ros.experiments.memory_demo import DEMO_SEED
from remem_vla_ros.sim.tasks import make_episode
from remem_vla_ros.sim.tasks.balanced import balanced_seeds


def _start_pads(seeds):
    return [make_episode('spatial', s).info['start_pad'] for s in seeds]


def test_the_spatial_demo_starts_once_on_every_pad():
    # Consecutive seeds would start three times on one pad (200000-200002 all middle), and a
    # demo that always returns to one pad cannot show that the policy remembers.
    assert _start_pads(range(DEMO_SEED, DEMO_SEED + 3)) == ['middle'] * 3
    seeds = balanced_seeds('spatial', 3, DEMO_SEED)
    assert sorted(_start_pads(seeds)) == ['left', 'middle', 'right']
    assert seeds[0] == DEMO_SEED and all(s >= DEMO_SEED for s in seeds)


def test_answers_take_turns_and_no_seed_repeats():
    seeds = balanced_seeds('spatial', 7, DEMO_SEED)
    pads = _start_pads(seeds)
    assert len(set(seeds)) == 7
    assert pads[:3] == pads[3:6] and pads[6] == pads[0]
    assert seeds == balanced_seeds('spatial', 7, DEMO_SEED)            # deterministic


def test_demos_from_seed_0_get_every_pad_equally_often():
    # Consecutive seeds are uneven: 0-39 start 19 right, 11 middle, 10 left.
    assert collections.Counter(_start_pads(range(40))) == {'right': 19, 'middle': 11, 'left': 10}
    seeds = balanced_seeds('spatial', 42)
    assert collections.Counter(_start_pads(seeds)) == {'right': 14, 'middle': 14, 'left': 14}
    assert len(set(seeds)) == 42 and min(seeds) == 0


def test_more_episodes_than_the_window_still_get_distinct_seeds():
    seeds = balanced_seeds('spatial', 5, DEMO_SEED, window=2)
    assert len(set(seeds)) == 5 and min(seeds) == DEMO_SEED


def test_a_negative_count_is_refused():
    with pytest.raises(ValueError, match='episodes must be >= 0'):
        balanced_seeds('spatial', -1)


def test_a_rare_answer_that_runs_out_is_a_warning(monkeypatch):
    """One seed in ten has the rare answer: 12 of 120 looked at, where 20 of 40 would be even."""
    import types

    from remem_vla_ros.sim import tasks
    monkeypatch.setitem(tasks.REGISTRY, 'rare', types.SimpleNamespace(
        truth=lambda info: {'rare': info['seed'] % 10 == 0}))
    monkeypatch.setattr(tasks, 'make_episode',
                        lambda task, seed: types.SimpleNamespace(info={'seed': seed}))
    with pytest.warns(UserWarning, match=r"balanced_seeds\('rare', 40\): not balanced, the "
                      r"seeds of rare=True \(12\) ran out in the 120 looked at from 0"):
        seeds = balanced_seeds('rare', 40)
    assert len(set(seeds)) == 40


def test_balanced_spatial_seeds_give_no_warning():
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        balanced_seeds('spatial', 42)


def test_the_answers_are_balanced_as_the_options_play_them():
    # A forced option skips its draw from the seed, and the options drawn after it shift, so
    # the seeds are picked with the options the demos get (the refusal below shows they are).
    for options in ({'order': 'red,green,yellow'}, {'cue_s': 10.0}):
        seeds = balanced_seeds('visual', 6, options=options)
        cues = [make_episode('visual', s, **options).info['cue'] for s in seeds]
        assert collections.Counter(cues) == {'red': 2, 'green': 2, 'yellow': 2}


def test_options_that_leave_one_answer_are_refused():
    with pytest.raises(ValueError, match="the options {'start_pad': 'left'} give every spatial "
                       "episode the answer return_pad=left: there are no answers to balance"):
        balanced_seeds('spatial', 3, options={'start_pad': 'left'})
