# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The policy API's invariants: gradients, ticks, memory identical in training and inference."""
import dataclasses

import pytest
import torch

from remem_vla_ros.model.policy import ReMemVLA
from model_fakes import fake_batch, small_config


def build(name='tiny', seed=0, **overrides):
    torch.manual_seed(seed)
    return ReMemVLA(small_config(name, **overrides))


def test_shapes_of_both_apis(backbone_preset):
    policy = build(backbone_preset)
    c = policy.config
    batch = fake_batch(c, size=96)   # views are resized to image_size inside
    losses, memory = policy.compute_loss(batch, policy.initial_memory(3))
    assert set(losses) == {'loss', 'action', 'image'} and losses['loss'].ndim == 0
    assert memory.step.tolist() == [1, 1, 1]
    chunk, memory, extras = policy.sample_actions(batch, memory, return_pop=True)
    assert chunk.shape == (3, c.action_head.chunk_size, c.action_dim)
    assert extras['pop'].shape == (3, 16, 16, 3) and extras['pop'].dtype == torch.uint8
    assert memory.step.tolist() == [2, 2, 2]


def test_gradients_reach_every_learnable_part_and_never_the_backbone(backbone_preset):
    policy = build(backbone_preset, **{'use_state': True})
    policy.set_normalization({'min': [-1.0] * 7, 'max': [1.0] * 7})
    # ema_anchor gives the memory base queries a gradient at every tick (t = 0 here anyway).
    losses, _ = policy.compute_loss(fake_batch(policy.config), policy.initial_memory(3))
    losses['loss'].backward()
    for name, p in policy.named_parameters():
        if name.startswith('backbone.'):
            assert not p.requires_grad and p.grad is None, name
        else:
            assert p.grad is not None and p.grad.abs().sum() > 0, f'no gradient reaches {name}'
    names = {id(p): n for n, p in policy.named_parameters()}
    assert not any(names[id(p)].startswith('backbone.') for p in policy.trainable_parameters())
    assert len(policy.trainable_parameters()) == sum(
        1 for n, p in policy.named_parameters() if not n.startswith('backbone.'))


def test_no_gradient_crosses_a_tick():
    """At t = 1 with ema_state the frame queries are the detached state: tick 0 gets nothing."""
    policy = build(**{'memory.propagation': 'ema_state'})
    batch = fake_batch(policy.config)
    _, memory = policy.compute_loss(batch, policy.initial_memory(3))
    for tensor in (memory.frame, memory.chunk, memory.chunk_capture):
        assert not tensor.requires_grad and tensor.grad_fn is None
    losses, _ = policy.compute_loss(batch, memory)
    losses['loss'].backward()
    assert policy.memory.frame_base.grad is None or policy.memory.frame_base.grad.abs().sum() == 0
    # The chunk level is still at its base queries before the first boundary, so it learns.
    assert policy.memory.chunk_base.grad.abs().sum() > 0


def stream_memory(policy, episode, train: bool, walk: bool = False):
    """Feed an episode tick by tick; return the queries fed at every tick. ``walk``: only
    advance the memory (advance_memory, the replayed stream's walk)."""
    memory = policy.initial_memory(1)
    fed = []
    optimizer = torch.optim.SGD(policy.trainable_parameters(), lr=0.0)
    for batch in episode:
        fed.append(tuple(q.detach().clone() for q in policy.memory.queries(memory)))
        if walk:
            memory = policy.advance_memory(batch['images'], batch['instructions'], memory)
        elif train:
            losses, memory = policy.compute_loss(batch, memory)
            optimizer.zero_grad()
            losses['loss'].backward()
            optimizer.step()
        else:
            _, memory, _ = policy.sample_actions(batch, memory,
                                                 torch.Generator().manual_seed(0))
    return fed, memory


@pytest.mark.parametrize('propagation', ['ema_state', 'ema_anchor'])
def test_training_and_inference_memory_are_identical(backbone_preset, propagation):
    policy = build(backbone_preset, **{'memory.propagation': propagation})
    episode = [fake_batch(policy.config, B=1, seed=t) for t in range(7)]
    fed_train, end_train = stream_memory(policy, episode, train=True)
    for other in (dict(train=False), dict(train=False, walk=True)):
        fed_other, end_other = stream_memory(policy, episode, **other)
        for t, (a, b) in enumerate(zip(fed_train, fed_other)):
            assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1]), f'tick {t}, {other}'
        for name in ('step', 'frame', 'chunk', 'chunk_capture'):
            assert torch.equal(getattr(end_train, name), getattr(end_other, name)), name


def test_chunk_memory_of_the_policy_changes_only_at_boundaries():
    policy = build()   # chunk_interval 3
    episode = [fake_batch(policy.config, B=1, seed=t) for t in range(8)]
    fed, _ = stream_memory(policy, episode, train=False)
    for t in range(1, 8):
        assert (not torch.equal(fed[t][1], fed[t - 1][1])) == (t % 3 == 0), t
        assert not torch.equal(fed[t][0], fed[t - 1][0]), t


def test_a_reset_touches_exactly_the_reset_samples():
    policy = build()
    batch = fake_batch(policy.config)
    memory = policy.initial_memory(3)
    for _ in range(4):
        _, memory, _ = policy.sample_actions(batch, memory)
    reset = policy.reset_memory(memory, torch.tensor([False, True, False]))
    fresh = policy.initial_memory(1)
    assert torch.equal(reset.frame[1], fresh.frame[0]) and reset.step[1] == 0
    for i in (0, 2):
        assert torch.equal(reset.frame[i], memory.frame[i])
        assert torch.equal(reset.chunk_capture[i], memory.chunk_capture[i])
        assert reset.step[i] == 4


def test_ddim_is_deterministic_with_a_seeded_generator():
    policy = build()
    batch = fake_batch(policy.config)
    memory = policy.initial_memory(3)
    a, _, _ = policy.sample_actions(batch, memory, torch.Generator().manual_seed(7))
    b, _, _ = policy.sample_actions(batch, memory, torch.Generator().manual_seed(7))
    c, _, _ = policy.sample_actions(batch, memory, torch.Generator().manual_seed(8))
    assert torch.equal(a, b) and not torch.equal(a, c)


def test_padded_action_steps_do_not_change_the_loss():
    policy = build()
    batch = fake_batch(policy.config)
    mask = torch.ones(3, 4, dtype=torch.bool)
    mask[:, 2:] = False
    other = dict(batch, actions=batch['actions'].clone(), action_mask=mask)
    other['actions'][:, 2:] = 123.0
    torch.manual_seed(0)
    a, _ = policy.compute_loss(dict(batch, action_mask=mask), policy.initial_memory(3))
    torch.manual_seed(0)
    b, _ = policy.compute_loss(other, policy.initial_memory(3))
    assert torch.equal(a['action'], b['action'])


def test_actions_come_back_in_robot_units():
    policy = build()
    low, high = [-3.0, -2, -1, 0, 1, 2, 0], [3.0, 2, 1, 0, 2, 4, 1]
    policy.set_normalization({'min': low, 'max': high})
    chunk, _, _ = policy.sample_actions(fake_batch(policy.config), policy.initial_memory(3))
    # DDIM clips x0 to [-1, 1], so samples stay inside the dataset's range; the constant
    # dimension (min == max == 0) stays exactly at its constant.
    assert (chunk >= torch.tensor(low) - 1e-5).all() and (chunk <= torch.tensor(high) + 1e-5).all()
    assert torch.all(chunk[..., 3] == 0.0)


def test_bad_inputs_are_clear_errors():
    policy = build()
    batch = fake_batch(policy.config)
    memory = policy.initial_memory(3)
    with pytest.raises(ValueError, match='V=2'):
        policy.sample_actions(dict(batch, images=batch['images'][:, :1]), memory)
    with pytest.raises(ValueError, match='memory holds 3 samples'):
        policy.sample_actions(dict(batch, images=batch['images'][:2],
                                   instructions=batch['instructions'][:2]), memory)
    with pytest.raises(ValueError, match='actions must be'):
        policy.compute_loss(dict(batch, actions=batch['actions'][:, :2]), memory)
    with pytest.raises(ValueError, match='uint8'):
        policy.sample_actions(dict(batch, images=batch['images'].float()), memory)


def test_noise_samples_average_the_loss_over_that_many_draws():
    """noise_samples = n is the plain DDPM loss over each sample repeated n times (each with
    its own timestep and noise), so it is the same estimator with n times the draws."""
    from remem_vla_ros.model.config import ActionHeadConfig
    from remem_vla_ros.model.heads import ActionHead
    torch.manual_seed(0)
    repeated = ActionHead(ActionHeadConfig(chunk_size=5, noise_samples=3), 7, 16, None)
    plain = ActionHead(ActionHeadConfig(chunk_size=5, noise_samples=1), 7, 16, None)
    plain.load_state_dict(repeated.state_dict())
    actions, mask = torch.rand(2, 5, 7) * 2 - 1, torch.ones(2, 5, dtype=torch.bool)
    cond = torch.randn(2, 4, 16)
    torch.manual_seed(1)
    a = repeated.loss(actions, mask, repeated.cond_in(cond))
    torch.manual_seed(1)
    b = plain.loss(*(x.repeat_interleave(3, 0) for x in (actions, mask, plain.cond_in(cond))))
    torch.testing.assert_close(a, b)


def test_sample_prediction_trains_on_x0_and_samples_what_it_predicts():
    """prediction='sample': the loss is on the clean chunk, and DDIM with a denoiser that
    always predicts the same x0 returns exactly that x0 (the implied noise is consistent)."""
    from remem_vla_ros.model.config import ActionHeadConfig
    from remem_vla_ros.model.heads import ActionHead
    torch.manual_seed(0)
    head = ActionHead(ActionHeadConfig(chunk_size=5, prediction='sample'), 7, 16, None)
    x0 = torch.rand(2, 5, 7) * 1.6 - 0.8
    head.predict_noise = lambda noisy, t, cond: x0
    cond = torch.zeros(2, 4, 64)
    torch.testing.assert_close(head.sample(cond, torch.Generator().manual_seed(0), steps=10), x0,
                               rtol=0, atol=1e-4)
    mask = torch.ones(2, 5, dtype=torch.bool)
    assert float(head.loss(x0, mask, cond)) == 0.0         # a perfect x0 costs nothing
    with pytest.raises(Exception, match="prediction must be 'epsilon' or 'sample'"):
        ActionHeadConfig(prediction='v')


def test_loss_weights_are_a_weighted_mean_over_samples():
    """A sample of weight 0 cannot change the loss; scaling every weight changes nothing."""
    policy = build()
    batch = fake_batch(policy.config)
    weights = torch.tensor([1.0, 3.0, 0.0])
    other = dict(batch, actions=batch['actions'].clone())
    other['actions'][2] = -batch['actions'][2] + 0.5

    def loss(b, w):
        torch.manual_seed(0)
        return policy.compute_loss(dict(b, loss_weight=w), policy.initial_memory(3))[0]['action']
    torch.testing.assert_close(loss(batch, weights), loss(other, weights))
    torch.testing.assert_close(loss(batch, weights), loss(batch, weights * 7))
    assert not torch.allclose(loss(batch, torch.ones(3)), loss(other, torch.ones(3)))


def relative_policy():
    policy = build(**{'use_state': True, 'action_frame': 'relative'})
    K = policy.config.action_head.chunk_size
    low = [[-0.01 * (k + 1)] * 6 + [0.0] for k in range(K)]   # step k moves up to 1 cm/step
    high = [[0.02 * (k + 1)] * 6 + [1.0] for k in range(K)]
    policy.set_normalization({'min': low, 'max': high},
                             {'min': [-3.0] * 6 + [0.0], 'max': [3.0] * 6 + [1.0]})
    return policy, torch.tensor(low), torch.tensor(high)


def test_relative_frame_adds_the_joint_state_to_what_the_head_samples(monkeypatch):
    """action_frame 'relative': the head models chunk minus joint state, normalised per chunk
    step; the robot still gets absolute joint positions, the gripper unshifted."""
    policy, low, high = relative_policy()
    batch = fake_batch(policy.config)
    monkeypatch.setattr(policy.action_head, 'sample',
                        lambda cond, generator=None, steps=None: torch.zeros(
                            cond.shape[0], low.shape[0], low.shape[1]))   # the range centres
    chunk, _, _ = policy.sample_actions(batch, policy.initial_memory(3))
    centre = (low + high) / 2
    expected = centre.expand(3, -1, -1).clone()
    expected[..., :6] += batch['state'][:, None, :6]
    torch.testing.assert_close(chunk, expected)
    assert torch.equal(chunk[..., 6], centre[:, 6].expand(3, -1))    # the gripper: absolute


def test_relative_frame_trains_on_chunk_minus_state(monkeypatch):
    policy, low, high = relative_policy()
    batch = fake_batch(policy.config)
    seen = {}
    monkeypatch.setattr(policy.action_head, 'loss', lambda target, mask, cond, weight=None:
                        seen.setdefault('target', target).sum() * 0)
    policy.compute_loss(batch, policy.initial_memory(3))
    shifted = batch['actions'].clone()
    shifted[..., :6] -= batch['state'][:, None, :6]
    torch.testing.assert_close(seen['target'],
                               policy.action_normalizer.normalize(shifted).clamp(-1, 1))


def test_without_state_input_the_state_only_shifts_the_relative_chunk():
    """state_input false: the head never sees the joints (no copycat shortcut), so moving the
    state by d moves the whole chunk's joints by d and nothing else; the gripper stays."""
    policy = build(**{'use_state': True, 'action_frame': 'relative', 'state_input': False})
    assert policy.action_head.state_in is None
    K = policy.config.action_head.chunk_size
    policy.set_normalization({'min': [[-0.01 * (k + 1)] * 6 + [0.0] for k in range(K)],
                              'max': [[0.02 * (k + 1)] * 6 + [1.0] for k in range(K)]},
                             {'min': [-3.0] * 6 + [0.0], 'max': [3.0] * 6 + [1.0]})
    batch = fake_batch(policy.config)
    moved = dict(batch, state=batch['state'] + torch.tensor([0.3] * 6 + [1.0]))

    def sample(b):
        return policy.sample_actions(b, policy.initial_memory(3),
                                     torch.Generator().manual_seed(0))[0]
    shift = sample(moved) - sample(batch)
    torch.testing.assert_close(shift[..., :6], torch.full_like(shift[..., :6], 0.3))
    torch.testing.assert_close(shift[..., 6], torch.zeros_like(shift[..., 6]))
    with pytest.raises(ValueError, match='use_state needs state'):
        policy.sample_actions(dict(batch, state=None), policy.initial_memory(3))


def test_relative_frame_needs_the_state():
    from remem_vla_ros.model.config import ConfigError
    with pytest.raises(ConfigError, match="'relative' needs use_state"):
        small_config(**{'action_frame': 'relative'})
    with pytest.raises(ConfigError, match='action_frame must be one of'):
        small_config(**{'use_state': True, 'action_frame': 'delta'})


@pytest.mark.parametrize('read', [False, True])
def test_the_connector_reads_the_memory_states_only_when_asked(read):
    """connector.read_memory_state: the fed memory states reach the action features beside
    the backbone's rows (held fixed here), and nothing else changes: the memory they come
    from advances as before, detached."""
    policy = build(**{'connector.read_memory_state': read})
    batch = fake_batch(policy.config)
    _, memory = policy.compute_loss(batch, policy.initial_memory(3))       # t = 1: real states
    hidden, fed, _ = policy._backbone_step(batch['images'], batch['instructions'], memory)
    moved = policy.memory.queries(dataclasses.replace(memory, frame=memory.frame + 1.0))
    same = torch.equal(policy._connect(hidden, fed)[0], policy._connect(hidden, moved)[0])
    assert same != read
    losses, after = policy.compute_loss(batch, memory)
    losses['loss'].backward()
    assert not after.frame.requires_grad and not after.chunk.requires_grad
    assert all(p.grad is not None for p in policy.connector.parameters())
    assert policy.connector.group_embed.shape[0] == (6 if read else 4)
