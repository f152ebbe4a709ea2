# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The model benchmark runs and prints the JSON fields BENCHMARKS.md relies on (not a timing)."""
import json

from remem_vla_ros.cli.main import main


def test_bench_model_prints_one_json_object(capsys):
    assert main(['bench', 'model', '--preset', 'tiny', '--ticks', '3', '--warmup', '1',
                 '--train-steps', '1', '--train-batch', '2']) == 0
    result = json.loads(capsys.readouterr().out)
    assert result['tick_ms_p50'] > 0 and result['tick_ms_p99'] >= result['tick_ms_p50']
    assert set(result['tick_parts_ms_p50']) == {'backbone', 'connector', 'ddim', 'image_head'}
    assert result['parameters']['frozen'] > 0 and result['parameters']['trainable'] > 0
    assert set(result['train_step_ms_p50']) == {'kv_cache', 'full_pass', 'full_over_kv_cache'}
    assert result['memory_norms']['fed_back_qt'] > 0
