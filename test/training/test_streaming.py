# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Slot streaming invariants: episode boundaries, one pass = every episode once, targets."""
import numpy as np
import pytest

from remem_vla_ros.data.dataset import LeRobotDataset
from remem_vla_ros.data.streaming import SlotStreamer, StreamConfig, StreamError
from remem_vla_ros.data.image_codec import decode_bytes
from fake_dataset import write_dataset

LENGTHS = (12, 7, 9, 15, 5, 10)


@pytest.fixture(scope='module')
def dataset(tmp_path_factory):
    return LeRobotDataset(write_dataset(tmp_path_factory.mktemp('ds'), LENGTHS))


def stream(dataset, slots=3, **kw):
    return SlotStreamer(dataset, list(range(len(LENGTHS))),
                        StreamConfig(slots=slots, chunk_size=4, pop_camera='third_person', **kw))


def test_slots_change_episode_only_at_a_boundary_and_every_episode_comes_once(dataset):
    s = stream(dataset, stagger=False)
    starts, previous = [], [None] * 3
    for _ in range(sum(LENGTHS) // 3 + 6):
        batch = s.next_batch()
        for i in range(3):
            e, f = int(batch['episode'][i]), int(batch['frame'][i])
            if previous[i] is not None and e != previous[i][0]:
                assert previous[i][1] == LENGTHS[previous[i][0]] - 1, 'left an episode early'
            if previous[i] is None or e != previous[i][0]:
                assert f == 0 and batch['reset'][i]
                starts.append(e)
            else:
                assert f == previous[i][1] + 1 and not batch['reset'][i]
            previous[i] = (e, f)
    assert sorted(starts[:len(LENGTHS)]) == list(range(len(LENGTHS)))   # pass 0: each once
    s.close()


def test_action_chunks_are_padded_with_the_last_action_and_masked(dataset):
    s = stream(dataset, slots=1)
    data = dataset.read_episode(s.queue[0])
    batches = [s.next_batch() for _ in range(data.length)]
    last = batches[-1]
    assert last['action_mask'][0].tolist() == [True, False, False, False]
    assert np.all(last['actions'][0] == data.action[-1])
    np.testing.assert_array_equal(batches[0]['actions'][0], data.action[:4])
    # POP target: the episode's first frame of the configured camera, at every frame.
    assert np.array_equal(batches[0]['pop_target'][0], batches[-1]['pop_target'][0])
    assert np.array_equal(batches[0]['pop_target'][0], batches[0]['images'][0, 1])
    s.close()


def test_start_slots_that_never_reach_where_episodes_part_are_reported(tmp_path, dataset):
    # The fixture's episodes differ from their first frame: start slots of 3 frames show that.
    assert stream(dataset, start_slots=2, start_frames=3).partings_past_start_frames() == {}
    assert stream(dataset).partings_past_start_frames() == {}        # no start slots
    # Every episode holds the same pose for 6 states: the targets part at frame 5 (the action
    # at t is the state at t + 1).
    shared = LeRobotDataset(write_dataset(tmp_path / 'shared', LENGTHS[:4], shared_frames=6,
                                          tasks=('follow the bar', 'follow it again')))
    late = SlotStreamer(shared, [0, 1, 2, 3], StreamConfig(slots=1, chunk_size=4,
                                                           start_slots=1, start_frames=3))
    assert late.partings_past_start_frames() == {'follow the bar': 5, 'follow it again': 5}
    covered = SlotStreamer(shared, [0, 1, 2, 3], StreamConfig(slots=1, chunk_size=4,
                                                              start_slots=1, start_frames=6))
    assert covered.partings_past_start_frames() == {}


def test_ranks_get_disjoint_episodes(dataset):
    queues = [stream(dataset, slots=2, rank=r, world_size=2).queue for r in range(2)]
    assert not set(queues[0]) & set(queues[1]) and len(queues[0]) == len(queues[1]) == 3


@pytest.mark.parametrize('steps', [2, 9])   # during the staggered lead-ins, and after
def test_state_round_trip_continues_identically(dataset, steps):
    a = stream(dataset)
    for _ in range(steps):
        a.next_batch()
    saved = a.state_dict()
    b = stream(dataset)
    b.load_state_dict(saved)
    for _ in range(12):
        x, y = a.next_batch(), b.next_batch()
        assert np.array_equal(x['images'], y['images']) and np.array_equal(x['episode'],
                                                                          y['episode'])
    a.close()
    b.close()


def test_too_few_episodes_for_the_slots(dataset):
    with pytest.raises(StreamError, match='fewer than the 7 slots'):
        stream(dataset, slots=7)


def test_loss_weights_are_the_episodes_keyframe_weights_at_the_served_frame(dataset):
    from remem_vla_ros.data.keyframes import keyframe_weights
    uniform = stream(dataset, slots=1)
    assert all(uniform.next_batch()['loss_weight'][0] == 1.0 for _ in range(20))
    uniform.close()
    s = stream(dataset, slots=1, keyframe_weight=5.0)
    data = dataset.read_episode(s.queue[0])
    expected = keyframe_weights(data.state, data.action, 4, 5.0)
    served = [float(s.next_batch()['loss_weight'][0]) for _ in range(data.length)]
    assert served == expected.tolist()
    s.close()
    s = stream(dataset, slots=1, keyframe_weight=5.0, keyframe_follow=3)
    followed = keyframe_weights(data.state, data.action, 4, 5.0, follow=3)
    assert (followed == 5.0).sum() > (expected == 5.0).sum()      # the move's start, too
    expected = followed
    served = [float(s.next_batch()['loss_weight'][0]) for _ in range(data.length)]
    assert served == expected.tolist()
    s.close()


def test_frames_the_policy_drove_walk_memory_with_no_action_loss(tmp_path):
    # Episode 0 is a takeover demo whose first 5 frames the policy drove.
    ds = LeRobotDataset(write_dataset(tmp_path / 'ds', (8, 6), policy_frames={0: 5}))
    for factor, before in ((0.0, 0.0), (0.5, 0.5)):
        s = SlotStreamer(ds, [0], StreamConfig(slots=1, chunk_size=4, stagger=False,
                                               keyframe_weight=1.0,
                                               policy_action_weight=factor))
        batches = [s.next_batch() for _ in range(8)]
        s.close()
        # Every frame is served, in order, from a reset: memory walks the policy's history...
        assert [int(b['frame'][0]) for b in batches] == list(range(8))
        assert batches[0]['reset'][0] and not any(b['reset'][0] for b in batches[1:])
        # ...and only the expert's actions are targets (or, asked for, the policy's weighted).
        assert [float(b['loss_weight'][0]) for b in batches] == [before] * 5 + [1.0] * 3
    # A dataset of other tools without the column: every frame the expert's.
    bare = LeRobotDataset(write_dataset(tmp_path / 'bare', (8, 6),
                                        drop_feature='is_expert_action'))
    assert bare.read_episode(0).expert.all()


def test_start_slots_walk_only_first_frames_and_resume_draws_the_same(dataset):
    a = stream(dataset, slots=2, start_slots=2, start_frames=3)
    assert a.rows == 4
    walked = {}                                      # start slot -> [(episode, frame)]
    for _ in range(12):
        batch = a.next_batch()
        assert batch['images'].shape[0] == batch['actions'].shape[0] == 4
        for row in (2, 3):
            e, f = int(batch['episode'][row]), int(batch['frame'][row])
            walked.setdefault(row, []).append((e, f))
            assert bool(batch['reset'][row]) == (f == 0)
            data = dataset.read_episode(e)
            steps = np.minimum(np.arange(f, f + 4), data.length - 1)
            np.testing.assert_array_equal(batch['actions'][row], data.action[steps])
            for v, camera in enumerate(dataset.camera_names):
                np.testing.assert_array_equal(batch['images'][row, v],
                                              decode_bytes(data.images[camera][f]))
    for row, steps in walked.items():        # frames 0, 1, 2 of an episode, then a new one
        assert [f for _, f in steps] == [0, 1, 2] * 4
        assert len({e for e, _ in steps}) > 1
    b = stream(dataset, slots=2, start_slots=2, start_frames=3)
    b.load_state_dict(a.state_dict())
    for _ in range(7):
        x, y = a.next_batch(), b.next_batch()
        assert np.array_equal(x['episode'], y['episode']) and np.array_equal(x['frame'],
                                                                             y['frame'])
        assert np.array_equal(x['images'], y['images'])
    a.close()
    b.close()


def test_staggered_slots_walk_a_lead_in_then_their_queue_out_of_phase(tmp_path):
    """Over episodes of one length, slot i is i/B of an episode ahead of slot 0, for good."""
    equal = LeRobotDataset(write_dataset(tmp_path / 'ds', (12,) * 6))
    s = SlotStreamer(equal, list(range(6)), StreamConfig(slots=3, chunk_size=4))
    batches = [s.next_batch() for _ in range(40)]
    frames = np.array([b['frame'] for b in batches])                   # (steps, slots)
    episodes = np.array([b['episode'] for b in batches])
    # Lead-ins of 0, 4 and 8 frames: each an in-order walk from a reset, then frame 0 again.
    for slot, lead in enumerate((0, 4, 8)):
        walk = list(range(lead)) + list(range(12)) * 4
        assert frames[:, slot].tolist() == walk[:40]
        starts = [t for t in range(40) if batches[t]['reset'][slot]]
        assert starts == [t for t, f in enumerate(walk[:40]) if f == 0]
    # From step 8 on the phases differ by 4 frames, slot to slot, at every step.
    assert all(len(set((frames[t] + np.array([0, 4, 8])) % 12)) == 1 for t in range(8, 40))
    # After the lead-ins the queue still gives every episode once per pass: the first six
    # episodes started there, in step order, are the six episodes.
    queued = sorted((t, slot) for slot, lead in enumerate((0, 4, 8))
                    for t in range(lead, 40) if frames[t, slot] == 0)
    assert sorted(int(episodes[t, slot]) for t, slot in queued[:6]) == list(range(6))
    s.close()
    lockstep = SlotStreamer(equal, list(range(6)), StreamConfig(slots=3, chunk_size=4,
                                                                stagger=False))
    assert all(len(set(lockstep.next_batch()['frame'])) == 1 for _ in range(30))
    lockstep.close()
