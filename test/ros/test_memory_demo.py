# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla demo (make demo): one episode per task through the real processes, success per
task printed, a plot and an image strip per episode written."""
import json

from remem_vla_ros.cli.main import main
from tiny_checkpoint import tiny_checkpoint


def test_the_demo_runs_the_closed_loop_and_writes_plot_and_strips(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['demo', '--checkpoint', str(checkpoint), '--tasks', 'visual', '--out',
                 str(tmp_path / 'demo'), '--no-progress']) == 0
    printed = capsys.readouterr().out
    assert 'visual: 0% success over 1 episode(s) (chance 33%); no coloured block touched' \
        in printed
    result = json.loads((tmp_path / 'demo/demo.json').read_text())['visual']
    assert result['mode'] == 'ros' and result['outcomes'][0]['policy_chunks'] > 80
    assert (tmp_path / 'demo/demo.png').stat().st_size > 0
    assert (tmp_path / 'demo/strips/visual_200000.png').stat().st_size > 0


def test_a_missing_checkpoint_is_a_clear_error(tmp_path, capsys):
    assert main(['demo', '--checkpoint', str(tmp_path / 'nothing'), '--out',
                 str(tmp_path / 'demo')]) == 2
    assert 'no checkpoint at' in capsys.readouterr().err
