# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""side_by_side: work in spawned processes, the results in the items' order, failures raised."""
import math

import pytest

from remem_vla_ros.cores import cores, side_by_side, threads_per_job


def test_side_by_side_returns_the_results_in_the_items_order_and_reports_each():
    finished = []
    items = [16.0, 1.0, 9.0, 4.0, 25.0]
    assert side_by_side(2, math.sqrt, items, lambda item, result: finished.append(
        (item, result))) == [4.0, 1.0, 3.0, 2.0, 5.0]
    assert sorted(finished) == sorted(zip(items, [4.0, 1.0, 3.0, 2.0, 5.0]))


def test_a_failing_item_is_raised_in_the_caller():
    with pytest.raises(ValueError, match='math domain error'):
        side_by_side(2, math.sqrt, [4.0, -1.0, 9.0])


def test_each_job_gets_a_share_of_the_cores():
    assert threads_per_job(1) == cores()
    assert threads_per_job(cores()) == 1 and threads_per_job(4 * cores()) == 1
