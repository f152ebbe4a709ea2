# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The bag2dataset benchmark runs and prints the fields BENCHMARKS.md relies on (not a timing)."""
import json

from remem_vla_ros.cli.main import main


def test_bench_bag2dataset_prints_one_json_object(capsys):
    assert main(['bench', 'bag2dataset', '--duration', '1.5', '--width', '64', '--height', '48',
                 '--bags', '2', '--workers', '2']) == 0
    result = json.loads(capsys.readouterr().out)
    assert result['frames_per_bag'] == 14
    assert 0 < result['ratio_to_raw_bound'] and result['speedup'] > 0
    assert result['peak_rss_mb_1x'] > 0 and result['peak_rss_mb_4x'] > 0
