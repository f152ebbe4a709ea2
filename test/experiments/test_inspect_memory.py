# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla inspect: per-tick memory norms and updates at both levels, POP beside its target."""
import json

from remem_vla_ros.cli.main import main
from tiny_checkpoint import tiny_checkpoint


def test_inspect_shows_both_memory_clocks_and_the_pop_images(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['inspect', '--checkpoint', str(checkpoint), '--task', 'temporal',
                 '--max-duration', '4', '--execute-ticks', '15', '--ddim-steps', '3',
                 '--out', str(tmp_path / 'out')]) == 0
    report = json.loads((tmp_path / 'out/memory.json').read_text())
    assert (report['execute_ticks'], report['ddim_steps']) == (15, 3)
    ticks = report['ticks']
    assert len(ticks) == 40 and [t['step'] for t in ticks] == list(range(len(ticks)))
    # The frame level changes every tick; the chunk level only where a chunk ends (k = 30).
    assert all(t['frame_update'] > 0 for t in ticks)
    changed = [t['step'] for t in ticks if t['chunk_update'] > 0]
    assert changed and all(step % 30 in (0, 29) for step in changed), changed
    assert report['pop_target'] == 'first' and report['pop_mean_abs_error'] > 0
    for name in ('memory.png', 'pop.png'):
        assert (tmp_path / 'out' / name).stat().st_size > 0


def test_bad_control_options_are_refused_before_the_episode(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    for flags, message in ((['--execute-ticks', '0'], '--execute-ticks must be >= 1'),
                           (['--ddim-steps', '101'], '--ddim-steps must be in [1, 100]')):
        assert main(['inspect', '--checkpoint', str(checkpoint), '--task', 'temporal', *flags,
                     '--out', str(tmp_path / 'out')]) == 2
        assert message in capsys.readouterr().err
        assert not (tmp_path / 'out').exists()


def test_a_directory_that_is_not_a_checkpoint_is_one_line_and_writes_nothing(tmp_path, capsys):
    assert main(['inspect', '--checkpoint', str(tmp_path / 'nothing'), '--task', 'temporal',
                 '--out', str(tmp_path / 'out')]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        f'remem-vla inspect: {tmp_path / "nothing"} is not a checkpoint: config.json not found']
    assert not (tmp_path / 'out').exists()
