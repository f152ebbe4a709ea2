# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""--torch-threads on the commands that run a checkpoint in this process: one thread unless
asked (policy_node's default; two ran an evaluation about 14 times slower beside other
jobs), and a count below 1 refused before anything runs or is written."""
import pytest
import torch

from remem_vla_ros.cli.main import main


@pytest.fixture
def restore_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def _commands(tmp_path):
    """Each command that runs a checkpoint here, with what it would write (probe prints
    only)."""
    out = tmp_path / 'out'
    return {
        'eval': (['eval', '--policy', 'expert', '--task', 'spatial', '--episodes', '1',
                  '--json', str(out)], out),
        'probe': (['probe', '--checkpoint', str(tmp_path / 'ckpt')], None),
        'inspect': (['inspect', '--checkpoint', str(tmp_path / 'ckpt'), '--task', 'spatial',
                     '--out', str(out)], out),
        'open-loop': (['open-loop', '--checkpoint', str(tmp_path / 'ckpt'), '--dataset',
                       str(tmp_path / 'ds'), '--json', str(out)], out),
        'gen-demos': (['gen-demos', '--task', 'spatial', '--episodes', '1', '--mode', 'fast',
                       '--out', str(out)], out),
    }


@pytest.mark.parametrize('command', ['eval', 'probe', 'inspect', 'open-loop', 'gen-demos'])
def test_fewer_than_one_torch_thread_is_refused_before_anything_runs(
        tmp_path, capsys, restore_threads, command):
    argv, written = _commands(tmp_path)[command]
    torch.set_num_threads(2)
    assert main(argv + ['--torch-threads', '0']) == 2
    printed = capsys.readouterr()
    assert f'remem-vla {command}: --torch-threads must be >= 1, got 0' in printed.err
    assert printed.out == ''
    assert written is None or not written.exists()
    assert torch.get_num_threads() == 2


@pytest.mark.parametrize('given,expected', [([], 1), (['--torch-threads', '2'], 2)])
def test_an_evaluation_runs_on_the_threads_asked_for_one_by_default(
        tmp_path, restore_threads, given, expected):
    torch.set_num_threads(3 - expected)             # the other count, so the change shows
    assert main(['eval', '--policy', 'expert', '--task', 'spatial', '--episodes', '1',
                 '--max-duration', '0.2', '--no-progress', *given]) == 0
    assert torch.get_num_threads() == expected
