# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Min-max normalisation: a dimension the demos hold still is a constant, not a channel."""
import pytest
import torch

from remem_vla_ros.model.normalization import STILL_HALF_RANGE, RangeNormalizer

# wrist_2 over the 40 simulated spatial demos: 3.3e-6 rad of IK round-off around -pi/2.
WRIST_2 = (-1.5708009004592896, -1.5707975625991821)


def test_a_joint_held_still_maps_to_zero_whatever_it_reads_and_back_to_its_constant():
    norm = RangeNormalizer(2, [0.0, WRIST_2[0]], [1.0, WRIST_2[1]])
    # 0.1 mrad off the demos' wrist_2 (the closed-loop arm) is 30x its range: still 0, where
    # stretching the range to [-1, 1] would have fed the model about -60.
    x = norm.normalize(torch.tensor([[0.75, -1.5707]]))
    assert x.tolist() == [[0.5, 0.0]]
    assert norm.still() == [False, True]
    back = norm.unnormalize(torch.tensor([[0.5, 1.0]]))
    assert back[0, 0].item() == pytest.approx(0.75)
    assert back[0, 1].item() == pytest.approx(sum(WRIST_2) / 2, abs=1e-7)


def test_a_joint_that_moves_a_little_more_is_normalised():
    half = 2 * STILL_HALF_RANGE
    norm = RangeNormalizer(1, [-half], [half])
    assert norm.normalize(torch.tensor([half / 2])).item() == pytest.approx(0.5)
    assert norm.unnormalize(torch.tensor([-1.0])).item() == pytest.approx(-half)
