# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""eval --mode ros: the real processes in real time. A checkpoint drives one short episode end
to end through policy_node, and the two modes agree seed by seed."""
import json

import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.sim.evaluation import POLICY_HZ, evaluate
from tiny_checkpoint import tiny_checkpoint


def test_a_checkpoint_drives_one_episode_through_the_real_nodes(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    out = tmp_path / 'ros.json'
    assert main(['eval', '--checkpoint', str(checkpoint), '--task', 'visual', '--mode', 'ros',
                 '--episodes', '1', '--max-duration', '3', '--json', str(out),
                 '--stamp-trajectories', '--schedule-phase', 'random', '--no-progress']) == 0
    result = json.loads(out.read_text())
    assert result['mode'] == 'ros' and result['episodes'] == 1
    outcome = result['outcomes'][0]
    # A random policy near HOME touches nothing in 3 s; the scene said so on ~/task_state.
    assert outcome['success'] is False and outcome['cause'] == 'no coloured block touched'
    # policy_node drove it: a chunk per tick, never above 10 Hz (DDS may add one at the edges),
    # and ticking all along. The lower bound is 2 Hz, not 10: on a loaded 2-core CI machine the
    # tiny checkpoint's tick (its 20 DDIM steps beside the scene and the arm) was seen at 4 Hz.
    duration = outcome['duration_s']
    assert 2.0 * duration <= outcome['policy_chunks'] <= POLICY_HZ * duration + 2
    assert result['chance'] == pytest.approx(1 / 3, abs=1e-4)
    assert (tmp_path / 'ros.png').stat().st_size > 0
    # What the real clock did, from policy_node's /diagnostics: the frames sim_scene_node
    # stamps at their render are younger than the staleness limit when a tick uses them.
    timing = result['policy_timing']
    assert timing['tick_rate_hz'] > 0 and timing['tick_ms_mean'] > 0
    for camera in ('wrist', 'third_person'):
        assert 0 <= timing[f'frame_age_ms.{camera}_mean'] < 200
    # sim_scene_node stamps a frame with the /joint_states stamp of the arm state it shows, so
    # policy_node pairs the model's joint state with its frames (observation.pair_by_stamp).
    # A tick whose frames are older than 0.2 s on a loaded machine may not; most must.
    assert timing['executed_ticks'] > 0
    assert timing['unpaired_ticks'] < 0.5 * timing['executed_ticks']
    # --stamp-trajectories reached policy_node; it reports publishes held up past the lead.
    assert result['policy_parameters']['smoothing.stamp_trajectories'] is True
    # --schedule-phase random reached it too (its reset replies name the first chunk's ticks,
    # which the graph takes as the instruction's reply; test_policy_node checks the draw).
    assert result['policy_parameters']['draw_schedule_phase'] is True
    assert result['schedule_phase'] == 'random'
    assert timing['late_publishes'] < 0.5 * timing['executed_ticks']
    # The mock arm took every trajectory, each on its stamp: planned, then received within
    # the tick's period on average (what a zero stamp would have added to the arm's lag). The
    # slowest may take longer: with two trainings beside it on 2 cores one took 111 ms.
    arm = result['arm']
    assert arm['accepted'] > 0 and arm['rejected_total'] == 0
    assert 0 < arm['stamp_delay_ms_mean'] < 100
    assert arm['stamp_delay_ms_mean'] <= arm['stamp_delay_ms_max'] < 300


def test_ros_and_fast_mode_agree_seed_by_seed(tmp_path):
    """The memoryless oracle (its guesses fixed by the seed) through the real processes in
    real time, and through the core classes on a simulated clock: the same outcomes, and
    timelines with the same events at nearly the same times."""
    options = {'delay_s': 0.5}
    ros = main(['eval', '--policy', 'memoryless-oracle', '--task', 'visual', '--mode', 'ros',
                '--episodes', '3', '--task-option', 'delay_s=0.5', '--json',
                str(tmp_path / 'ros.json'), '--timeline', str(tmp_path / 'ros'),
                '--no-progress'])
    assert ros == 0
    ros = json.loads((tmp_path / 'ros.json').read_text())
    fast = evaluate('visual', 3, 'memoryless-oracle', options=options, progress=False,
                    timelines=tmp_path / 'fast')
    assert [(o['success'], o['cause']) for o in ros['outcomes']] == \
        [(o['success'], o['cause']) for o in fast['outcomes']]
    assert ros['by_answer'] == fast['by_answer']          # the answers read from the scene
    for seed in range(3):
        events = {mode: json.loads((tmp_path / mode / f'visual_{seed}.json').read_text())[
            'events'] for mode in ('ros', 'fast')}
        assert events['ros'] and [e['event'] for e in events['ros']] == \
            [e['event'] for e in events['fast']]
        # The expert streams on the wall clock there, the scene's clock here; task states
        # come 30 a second there.
        for in_ros, in_fast in zip(events['ros'], events['fast']):
            assert in_ros['time_s'] == pytest.approx(in_fast['time_s'], abs=0.3)
        assert (tmp_path / 'ros' / f'visual_{seed}.png').stat().st_size > 0
