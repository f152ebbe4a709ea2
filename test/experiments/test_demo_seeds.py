# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""make demo's episodes take turns over the answers memory must give."""
from remem_vla_ros.experiments.memory_demo import DEMO_SEED, demo_seeds
from remem_vla_ros.sim.tasks import make_episode


def _start_pads(seeds):
    return [make_episode('spatial', s).info['start_pad'] for s in seeds]


def test_the_spatial_demo_starts_once_on_every_pad():
    # Consecutive seeds would start three times on one pad (200000-200002 all middle), and a
    # demo that always returns to one pad cannot show that the policy remembers.
    assert _start_pads(range(DEMO_SEED, DEMO_SEED + 3)) == ['middle'] * 3
    seeds = demo_seeds('spatial', 3)
    assert sorted(_start_pads(seeds)) == ['left', 'middle', 'right']
    assert seeds[0] == DEMO_SEED and all(s >= DEMO_SEED for s in seeds)


def test_answers_take_turns_and_no_seed_repeats():
    seeds = demo_seeds('spatial', 7)
    pads = _start_pads(seeds)
    assert len(set(seeds)) == 7
    assert pads[:3] == pads[3:6] and pads[6] == pads[0]
    assert seeds == demo_seeds('spatial', 7)            # deterministic


def test_more_episodes_than_the_window_still_get_distinct_seeds():
    seeds = demo_seeds('spatial', 5, window=2)
    assert len(set(seeds)) == 5 and min(seeds) == DEMO_SEED
