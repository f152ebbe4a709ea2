# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""remem-vla probe --decision-tick: per stage, can a linear read-out name what memory holds?"""
import json

import numpy as np
import pytest

from remem_vla_ros.cli.main import main
from remem_vla_ros.experiments.readout_probe import (_episode_info, balanced_subset, drift,
                                                   fit_read_out, held_out_accuracy,
                                                   noise_share, PROBED, readout_probe,
                                                   signal_contrast, signal_share)
from remem_vla_ros.sim.tasks.common import COLORS
from tiny_checkpoint import tiny_checkpoint


def test_the_read_out_finds_a_signal_and_keeps_noise_at_chance():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(3), 10)
    means = rng.normal(size=(3, 200)) * 0.3            # a class offset in every feature
    assert held_out_accuracy(rng.normal(size=(30, 200)) + means[labels], labels) > 0.9
    # Pure noise stays near chance (a centring leak made it 100 %), and so does a constant.
    for seed in range(4):
        noise = np.random.default_rng(seed).normal(size=(30, 200))
        assert held_out_accuracy(noise, labels) <= 0.5
    assert held_out_accuracy(np.ones((30, 5)), labels) == 10 / 30
    with pytest.raises(ValueError, match='as many episodes of every class'):
        held_out_accuracy(np.ones((5, 2)), np.array([0, 0, 1, 1, 1]))


def test_the_signal_share_tells_a_loud_label_from_a_decodable_whisper():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(3), 20)
    points = np.eye(3)[labels] * 5.0                     # every class one point
    assert signal_share(points, labels) == pytest.approx(1.0)
    noise = rng.normal(size=(60, 400))
    assert signal_share(noise, labels) == pytest.approx(2 / 59, rel=0.2)
    assert signal_share(np.ones((60, 4)), labels) == 0.0
    # Three quiet features name the class exactly; 50 loud ones, the same in every class's
    # episodes (balanced over the classes, as the probe balances the block order), hold the
    # variance: decodable, and a whisper.
    loud = np.tile(rng.normal(size=(20, 50)) * 10.0, (3, 1))
    whisper = np.concatenate([loud, 0.1 * np.eye(3)[labels]], 1)
    assert held_out_accuracy(whisper, labels) == 1.0
    assert signal_share(whisper, labels) < 0.001


def test_the_signal_contrast_tells_a_loud_label_on_a_large_vector():
    labels = np.repeat(np.arange(3), 20)
    points = np.eye(3)[labels] * 5.0
    assert signal_contrast(points, labels) == pytest.approx(np.sqrt(2 / 3))
    assert signal_contrast(np.ones((60, 4)), labels) == 0.0
    assert signal_contrast(np.zeros((60, 4)), labels) == 0.0
    # The same classes on top of one vector 100 times their size: all of the variance between
    # the episodes is the label's, and it is 1 % of the vector.
    offset = np.concatenate([points, np.full((60, 1), 500.0)], 1)
    assert signal_share(offset, labels) == pytest.approx(1.0)
    assert signal_contrast(offset, labels) == pytest.approx(np.sqrt(2 / 3) * 5 / 500, rel=0.01)


def test_at_the_first_tick_only_what_sees_the_image_names_the_pad(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '0',
                 '--per-pad', '2', '--no-progress']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['episodes'] == 6 and report['chance'] == 0.333
    assert report['task'] == 'spatial'
    accuracy = report['held_out_accuracy']['start_pad']
    # Before the first update both memory states are the same for every episode...
    assert accuracy['frame_memory_state'] == accuracy['chunk_memory_state'] == 0.333
    # ...while the first frames of one pad are identical (no perturbation yet) and differ
    # from the other pads' in the block: every stage that sees the image separates them.
    for stage in ('backbone_action_rows', 'connector_action_features', 'action_condition'):
        assert accuracy[stage] == 1.0, stage
    chunk = report['chunk_end_joint0']
    assert chunk['noise_draws'] == 4 and 0.0 <= chunk['noise_share_of_variance'] <= 1.0
    assert chunk['by'] == 'start_pad'
    assert set(chunk['mean_per_value']) == {'left', 'middle', 'right'}
    # The fed demos' own joint 0 a chunk (3 s) later: each has turned to its pad (at tick 0
    # they are all at HOME, so a read one chunk too soon would give three equal values).
    demo = chunk['demo_per_value']
    assert demo['left'] > demo['middle'] + 0.2 > demo['right'] + 0.4


def test_a_tick_past_the_episode_is_a_clear_error(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '100000',
                 '--per-pad', '2', '--no-progress']) == 1
    assert 'is past the episode' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '5',
                 '--per-pad', '1', '--no-progress']) == 1
    assert 'at least 2 episodes per answer' in capsys.readouterr().err


def test_the_noise_share_tells_a_noise_driven_chunk_from_an_episode_driven_one():
    rng = np.random.default_rng(0)
    by_episode = np.repeat(rng.normal(size=(30, 1)), 4, axis=1)      # the same for every draw
    by_noise = np.repeat(rng.normal(size=(1, 4)), 30, axis=0)        # the same in every episode
    assert noise_share(by_episode) == 0.0
    assert abs(noise_share(by_noise) - 1.0) < 1e-12
    assert 0.3 < noise_share(by_episode + by_noise) < 0.7
    assert noise_share(np.zeros((3, 4))) == 0.0


def test_drift_is_zero_for_the_teacher_forced_cloud_and_counts_a_shift_in_pad_distances():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(3), 20)
    means = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    teacher = means[labels] + rng.normal(size=(60, 2)) * 0.05
    same = drift(teacher, labels, teacher, labels)
    assert same['closed_loop'] == same['teacher_forced'] < 0.1
    assert same['shift'] == 0.0 and same['closed_loop_between'] == 1.0
    centroids = [teacher[labels == k].mean(0) for k in range(3)]
    between = np.mean([np.linalg.norm(centroids[i] - centroids[j]) for i, j in
                       ((1, 0), (2, 0), (2, 1))])
    moved = drift(teacher, labels, teacher + [3 * between, 0.0], labels)
    assert abs(moved['shift'] - 3.0) < 1e-3 and abs(moved['closed_loop'] - 3.0) < 0.1
    assert moved['closed_loop_between'] == 1.0          # moved together: still as far apart
    one_pad = drift(teacher, labels, teacher[:5], labels[:5])
    assert one_pad['closed_loop_between'] is None       # not every pad in the closed loop
    # The read-out fitted on all of them names each one's pad.
    assert (fit_read_out(teacher, labels, 3)(teacher) == labels).all()


def test_at_the_first_tick_the_closed_loop_sees_what_the_teacher_forced_episodes_see(
        tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '0',
                 '--per-pad', '2', '--closed-loop', '2', '--execute-ticks', '15',
                 '--ddim-steps', '2', '--no-progress']) == 0
    closed = json.loads(capsys.readouterr().out)['closed_loop']
    assert [e['seed'] for e in closed['episodes']] == [100000, 100001]
    assert closed['ddim_steps'] == 2 and closed['execute_ticks'] == 15
    assert {e['start_pad'] for e in closed['episodes']} <= {'left', 'middle', 'right'}
    # Tick 0 is the scene's first frame and the arm at home in both: the closed-loop
    # episodes' features are their pad's teacher-forced ones (frames, resizing and state
    # read the same way in both paths), so no drift and every image stage names the pad.
    for stage in ('backbone_action_rows', 'connector_action_features', 'action_condition'):
        assert closed['stages'][stage]['start_pad']['accuracy'] == 1.0, stage
        assert closed['stages'][stage]['start_pad']['drift']['closed_loop'] < 1e-6, stage
    # Before the first update every memory state is the same: nothing to tell pads apart.
    assert closed['stages']['chunk_memory_state']['start_pad']['drift']['closed_loop'] is None


def test_closed_loop_flags_are_checked(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--closed-loop', '3']) == 2
    assert '--closed-loop needs --decision-tick' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '0',
                 '--per-pad', '2', '--closed-loop', '-1', '--no-progress']) == 1
    assert 'closed_loop must be >= 0' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', str(checkpoint), '--decision-tick', '0',
                 '--closed-loop', '1', '--execute-ticks', '0']) == 2
    assert '--execute-ticks must be >= 1' in capsys.readouterr().err


@pytest.mark.parametrize('per_answer', [2, 5, 20])
def test_the_visual_probe_episodes_balance_the_cue_and_its_slot(per_answer):
    """Both labels get as many episodes of every value (the balanced folds need it), and the
    options forced on each episode are the ones its labels are read from."""
    probed = PROBED['visual']
    episodes = [probed.episode(i, 100_000) for i in range(3 * per_answer)]
    assert len({seed for seed, _ in episodes}) == len(episodes)
    infos = [_episode_info('visual', seed, options) for seed, options in episodes]
    assert [info['cue'] for info in infos] == [options['cue'] for _, options in episodes]
    labels = probed.classes(infos)
    for label in ('cue', 'slot'):
        assert (np.bincount(labels[label], minlength=3) == per_answer).all(), label
    for info, slot in zip(infos, labels['slot']):
        assert info['order'].split(',')[slot] == info['cue']
    # The left block is not balanced by the episodes: it is scored on a balanced subset.
    left = labels['left_block']
    assert [tuple(COLORS)[k] for k in left] == [i['order'].split(',')[0] for i in infos]
    kept = balanced_subset(left)
    counts = np.bincount(left, minlength=3)
    assert (np.bincount(left[kept], minlength=3) == counts.min()).all()
    assert len(kept) == 3 * counts.min() and list(kept) == sorted(set(kept))


@pytest.mark.parametrize('per_answer', [2, 5])
@pytest.mark.parametrize('tick, done', [(20, 0), (21, 1), (65, 1), (110, 2)])
def test_the_sequential_probe_labels_the_decision_at_or_after_its_tick(tick, done, per_answer):
    """At the default 0.5 s rests the expert leaves READY at ticks 20, 65 and 110. A tick is
    labelled by the decision at or after it (next_button) and the one before (previous_button),
    both as frequent in every class, whatever the number of rounds."""
    probed = PROBED['sequential'].with_options({}, tick)
    assert probed.presses_done == done
    assert probed.labels == (('previous_button',) if done else ()) + ('next_button',)
    episodes = [probed.episode(i, 100_000) for i in range(3 * per_answer)]
    infos = [_episode_info('sequential', seed, options) for seed, options in episodes]
    assert len({seed for seed, _ in episodes}) == len(episodes)
    labels = probed.classes(infos)
    for label in probed.labels:
        assert (np.bincount(labels[label], minlength=3) == per_answer).all(), label
    for info, next_button in zip(infos, labels['next_button']):
        assert info['order'].split(',')[done] == tuple(COLORS)[next_button]
    if done:
        for info, previous in zip(infos, labels['previous_button']):
            assert info['order'].split(',')[done - 1] == tuple(COLORS)[previous]


def test_the_sequential_probe_follows_the_rests_and_refuses_a_tick_past_the_last_decision():
    assert PROBED['sequential'].with_options({'pause_s': 4.0}, 55).presses_done == 0
    assert PROBED['sequential'].with_options({'pause_s': 4.0}, 56).presses_done == 1
    assert PROBED['sequential'].with_options({'pause_s': 4.0}, 215).presses_done == 2
    with pytest.raises(ValueError, match="sequential's last decision is at tick 110 "
                       r'\(decisions at 20, 65, 110\): nothing is left to decide at tick 111'):
        PROBED['sequential'].with_options({}, 111)


def test_the_sequential_probe_reads_the_press_under_way(tmp_path, capsys):
    """Tick 24 with no rests (pause_s=0: decisions at ticks 15, 55, 95) is most of the way to
    the first button, previous_button: the frame and the state show where the arm goes, and
    the instruction names it first, so every stage that sees them names it, the frame memory
    too. The chunk memory is not written before tick 30: the same in every episode, at
    chance."""
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'sequential',
                 '--decision-tick', '24', '--per-answer', '3', '--task-option', 'pause_s=0',
                 '--closed-loop', '1', '--execute-ticks', '15', '--ddim-steps', '2',
                 '--no-progress']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['task'] == 'sequential' and report['options'] == {'pause_s': 0.0}
    assert report['episodes_scored'] == {'previous_button': 9, 'next_button': 9}
    assert report['chunk_end_joint0']['by'] == 'next_button'
    accuracy = report['held_out_accuracy']['previous_button']
    for stage in ('frame_memory_state', 'backbone_action_rows', 'connector_action_features',
                  'action_condition'):
        assert accuracy[stage] == 1.0, stage
    assert accuracy['chunk_memory_state'] == 0.333
    (episode,) = report['closed_loop']['episodes']
    assert set(episode) == {'seed', 'previous_button', 'next_button', 'success', 'cause'}
    # The probe balances the order itself.
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'sequential',
                 '--decision-tick', '20', '--task-option', 'order=red,green,yellow',
                 '--no-progress']) == 1
    assert "sets sequential's order itself" in capsys.readouterr().err


def test_at_the_first_tick_the_visual_frame_names_cue_and_left_block_but_not_their_lookup(
        tmp_path):
    """The first frames show the light and the blocks (no perturbation yet): every stage
    that sees the image names the cue and the left block. The slot follows from the two, but
    as a lookup (the cue's colour in the order), which no linear read-out of the raw frame's
    features does: a stage that names the slot has computed it."""
    report = readout_probe(str(tiny_checkpoint(tmp_path / 'ckpt')), tick=0, per_answer=5,
                           task='visual', progress=False)
    assert report['episodes_scored'] == {'cue': 15, 'left_block': 12, 'slot': 15}
    accuracy = report['held_out_accuracy']
    for stage in ('backbone_action_rows', 'connector_action_features',
                  'connector_hindsight_features', 'action_condition'):
        assert accuracy['cue'][stage] == accuracy['left_block'][stage] == 1.0, stage
        assert accuracy['slot'][stage] < 0.34, stage


def test_the_teacher_forced_chunk_is_sampled_with_the_closed_loops_ddim_steps(tmp_path,
                                                                             monkeypatch):
    """5 DDIM steps and a checkpoint's 20 disagreed on when the arm leaves READY: the chunk
    the probe reports must be sampled as the closed loop it is compared with samples."""
    from remem_vla_ros.model.policy import ReMemVLA
    steps_seen = []
    decode = ReMemVLA.decode_chunk

    def spy(self, condition, state, generator=None, steps=None):
        steps_seen.append(steps)
        return decode(self, condition, state, generator, steps)
    monkeypatch.setattr(ReMemVLA, 'decode_chunk', spy)
    checkpoint = str(tiny_checkpoint(tmp_path / 'ckpt'))
    given = readout_probe(checkpoint, tick=0, per_answer=2, task='visual', progress=False,
                          ddim_steps=1)
    assert given['chunk_end_joint0']['ddim_steps'] == 1 and set(steps_seen) == {1}
    steps_seen.clear()
    default = readout_probe(checkpoint, tick=0, per_answer=2, task='visual', progress=False)
    own = default['chunk_end_joint0']['ddim_steps']
    assert own > 1 and set(steps_seen) == {own}      # the tiny checkpoint's: 2


def test_a_balanced_subset_keeps_the_first_episodes_of_every_class():
    labels = np.array([0, 1, 1, 2, 0, 1, 2, 2, 2])
    assert list(balanced_subset(labels)) == [0, 1, 2, 3, 4, 6]
    assert list(balanced_subset(np.array([2, 0, 1]))) == [0, 1, 2]


def test_the_visual_probe_reads_the_cue_and_the_slot(tmp_path, capsys):
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'visual',
                 '--decision-tick', '0', '--per-answer', '2', '--closed-loop', '1',
                 '--execute-ticks', '15', '--ddim-steps', '2', '--no-progress']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['task'] == 'visual' and report['episodes'] == 6
    assert set(report['held_out_accuracy']) == {'cue', 'left_block', 'slot'}
    for label in ('cue', 'slot'):     # nothing written to memory yet: the same in every episode
        assert report['held_out_accuracy'][label]['chunk_memory_state'] == 0.333
    assert report['episodes_scored']['cue'] == report['episodes_scored']['slot'] == 6
    assert report['signal_share']['cue']['chunk_memory_state'] == 0.0   # one point so far
    assert 0.0 < report['signal_share']['cue']['backbone_action_rows'] <= 1.0
    assert report['signal_contrast']['cue']['chunk_memory_state'] == 0.0
    assert 0.0 < report['signal_contrast']['cue']['backbone_action_rows'] < 1.0
    # 6 episodes hold a left block colour once only: too few to score it (2 of each needed).
    assert report['episodes_scored']['left_block'] == 3
    assert set(report['held_out_accuracy']['left_block'].values()) == {None}
    assert set(report['signal_share']['left_block'].values()) == {None}
    assert report['chunk_end_joint0']['by'] == 'slot'
    (episode,) = report['closed_loop']['episodes']
    assert episode['seed'] == 100000 and {'cue', 'slot', 'success'} <= set(episode)
    assert set(report['closed_loop']['stages']['action_condition']) == {'cue', 'left_block',
                                                                         'slot'}
    # The first-frame probe renders the start pads, which visual has not.
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'visual']) == 2
    assert 'give --decision-tick T' in capsys.readouterr().err


def test_task_options_reach_every_probe_episode_teacher_forced_and_closed_loop(tmp_path,
                                                                               monkeypatch):
    import remem_vla_ros.experiments.readout_probe as readout
    import remem_vla_ros.sim.evaluation as evaluation
    played = {'teacher': [], 'closed': []}
    teacher_frames, run_episode = readout._teacher_frames, evaluation.run_episode

    def teacher(task, seed, options, *args, **kwargs):
        played['teacher'].append(dict(options))
        return teacher_frames(task, seed, options, *args, **kwargs)

    def closed(task, seed, policy, options=None, **kwargs):
        if policy == 'checkpoint':          # the teacher-forced frames are the expert's
            played['closed'].append(dict(options or {}))
        return run_episode(task, seed, policy, options, **kwargs)
    monkeypatch.setattr(readout, '_teacher_frames', teacher)
    monkeypatch.setattr(evaluation, 'run_episode', closed)
    report = readout_probe(str(tiny_checkpoint(tmp_path / 'ckpt')), tick=2, per_answer=2,
                           task='visual', progress=False, closed_loop=1, execute_ticks=15,
                           options={'cue_s': 10.0})
    assert report['options'] == {'cue_s': 10.0}
    # The probe's own cue and order stay balanced; the option is added to every episode.
    assert [o['cue_s'] for o in played['teacher']] == [10.0] * 6
    assert {o['cue'] for o in played['teacher']} == set(COLORS)
    assert played['closed'] == [{'cue_s': 10.0}]


def test_with_the_block_order_fixed_the_visual_probe_reads_the_cue_alone(tmp_path, capsys):
    """order=... fixes the block order (checkpoints/tiny-memory-visual's training): every
    episode, teacher-forced and closed loop, has that order, the cue takes turns, and the
    labels the order made (the left block, the slot) are gone: one is constant, the other
    the cue under another name."""
    probed = PROBED['visual'].with_options({'order': 'red,green,yellow'})
    episodes = [probed.episode(i, 100_000) for i in range(9)]
    infos = [_episode_info('visual', seed, {'order': 'red,green,yellow', **options})
             for seed, options in episodes]
    assert {info['order'] for info in infos} == {'red,green,yellow'}
    assert (np.bincount(probed.classes(infos)['cue'], minlength=3) == 3).all()
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'visual',
                 '--decision-tick', '0', '--per-answer', '2', '--closed-loop', '1',
                 '--execute-ticks', '15', '--ddim-steps', '2', '--no-progress',
                 '--task-option', 'order=red,green,yellow']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['options'] == {'order': 'red,green,yellow'}
    assert set(report['held_out_accuracy']) == {'cue'} and report['episodes_scored'] == {'cue': 6}
    # At tick 0 the light is on: the stages that see the frame name the cue.
    assert report['held_out_accuracy']['cue']['backbone_action_rows'] == 1.0
    assert report['chunk_end_joint0']['by'] == 'cue'
    (episode,) = report['closed_loop']['episodes']
    assert set(episode) == {'seed', 'cue', 'success', 'cause'}
    # The cue is still the probe's to balance, order given or not.
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'visual', '--decision-tick',
                 '0', '--task-option', 'order=red,green,yellow', '--task-option', 'cue=red',
                 '--no-progress']) == 1
    assert "sets visual's cue itself, to balance its labels: drop the task option(s) cue" in \
        capsys.readouterr().err


def test_task_options_the_probe_balances_or_the_task_lacks_are_refused(tmp_path, capsys):
    checkpoint = str(tiny_checkpoint(tmp_path / 'ckpt'))
    assert main(['probe', '--checkpoint', checkpoint, '--task', 'visual', '--decision-tick',
                 '2', '--task-option', 'cue=red', '--no-progress']) == 1
    assert "sets visual's cue, order itself, to balance its labels: drop the task option(s) " \
        'cue' in capsys.readouterr().err
    # The first-frame probe takes the task's options, but not the start pad it varies.
    assert main(['probe', '--checkpoint', checkpoint, '--task-option', 'cue_s=10']) == 2
    assert 'task spatial has no option cue_s' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', checkpoint, '--task-option', 'start_pad=left']) == 1
    assert 'plays every start_pad' in capsys.readouterr().err
    with pytest.raises(ValueError, match="knows the tasks spatial, visual, long_horizon, "
                       "sequential, not 'pick'"):
        readout_probe(checkpoint, tick=2, per_answer=2, task='pick', progress=False)
    assert main(['probe', '--checkpoint', checkpoint, '--task', 'visual', '--decision-tick',
                 '2', '--task-option', 'cue_s=99']) == 2
    assert 'task option cue_s must be in [0.2, 10], got 99.0' in capsys.readouterr().err


@pytest.mark.parametrize('per_answer', [2, 5, 20])
def test_the_long_horizon_probe_episodes_balance_the_cue_and_the_start_pad(per_answer):
    """Both labels as frequent in every class, whatever the number of rounds, and neither a
    function of the other (a read-out of one must not name the other for free)."""
    probed = PROBED['long_horizon']
    episodes = [probed.episode(i, 100_000) for i in range(3 * per_answer)]
    assert len({seed for seed, _ in episodes}) == len(episodes)
    infos = [_episode_info('long_horizon', seed, options) for seed, options in episodes]
    labels = probed.classes(infos)
    for label in ('cue', 'start_pad'):
        assert (np.bincount(labels[label], minlength=3) == per_answer).all(), label
    assert [tuple(COLORS)[k] for k in labels['cue']] == [info['cue'] for info in infos]
    pairs = set(zip(labels['cue'], labels['start_pad']))
    assert len(pairs) == min(9, 3 * per_answer)


def test_the_long_horizon_probe_reads_the_cue_and_the_start_pad(tmp_path, capsys):
    """At tick 2 the light is on and the block is on its start pad: the frame memory, written
    from the first frames, names both, and the stages that see the frame too (a cue's episodes
    differ in the pad and a pad's in the cue, so with 3 per answer a read-out fits on 2 of
    each); the chunk memory is not written before tick 30, the same in every episode. The
    touch's chunk goes by the cue. (duration_s=30: the shortest episode the task allows, so
    the expert episodes are quick to play.)"""
    checkpoint = tiny_checkpoint(tmp_path / 'ckpt')
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'long_horizon',
                 '--decision-tick', '2', '--per-answer', '3', '--ddim-steps', '2',
                 '--task-option', 'order=red,green,yellow', '--task-option', 'duration_s=30',
                 '--closed-loop', '1', '--execute-ticks', '15', '--no-progress',
                 '--curve', '1', '0', '--curve-plot', str(tmp_path / 'curve.png')]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['task'] == 'long_horizon' and report['episodes'] == 9
    assert report['episodes_scored'] == {'start_pad': 9, 'cue': 9}
    for label in ('start_pad', 'cue'):
        accuracy = report['held_out_accuracy'][label]
        assert accuracy['frame_memory_state'] == accuracy['backbone_frame_memory_rows'] == 1.0
        assert accuracy['backbone_action_rows'] > 0.8, label
        assert accuracy['chunk_memory_state'] == 0.333, label
    assert report['chunk_end_joint0']['by'] == 'cue'
    # The curve: the same read-outs at ticks 0 and 1 on the way, the decision tick last. At
    # tick 0 nothing is written yet: both memory states the same in every episode.
    curve = report['curve']
    assert curve['ticks'] == [0, 1, 2] and curve['seconds'] == [0.0, 0.1, 0.2]
    for label in ('start_pad', 'cue'):
        frame = curve['held_out_accuracy'][label]['frame_memory_state']
        assert frame[0] == 0.333 and frame[2] == 1.0, label
        assert curve['signal_share'][label]['chunk_memory_state'][0] == 0.0, label
        assert curve['held_out_accuracy'][label]['backbone_action_rows'][-1] == \
            report['held_out_accuracy'][label]['backbone_action_rows']
    assert (tmp_path / 'curve.png').stat().st_size > 10_000
    (episode,) = report['closed_loop']['episodes']
    assert set(episode) == {'seed', 'start_pad', 'cue', 'success', 'cause'}
    assert main(['probe', '--checkpoint', str(checkpoint), '--task', 'long_horizon',
                 '--decision-tick', '2', '--task-option', 'start_pad=left',
                 '--no-progress']) == 1
    assert "sets long_horizon's cue, start_pad itself, to balance its labels: drop the task " \
        'option(s) start_pad' in capsys.readouterr().err


def test_curve_ticks_outside_the_decision_window_are_refused(tmp_path, capsys):
    checkpoint = str(tiny_checkpoint(tmp_path / 'ckpt'))
    for ticks in (['2'], ['1', '5'], ['-1']):
        assert main(['probe', '--checkpoint', checkpoint, '--decision-tick', '2', '--curve',
                     *ticks, '--per-pad', '2', '--no-progress']) == 1
        assert 'curve ticks must lie in [0, 2) (before the decision tick)' in \
            capsys.readouterr().err
    assert main(['probe', '--checkpoint', checkpoint, '--curve', '1']) == 2
    assert '--curve and --curve-plot need --decision-tick T' in capsys.readouterr().err
    assert main(['probe', '--checkpoint', checkpoint, '--decision-tick', '2', '--curve-plot',
                 str(tmp_path / 'c.png')]) == 2
    assert '--curve-plot draws the --curve ticks: give them' in capsys.readouterr().err
    assert not (tmp_path / 'c.png').exists()
