# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Memory invariants: the paper's equations per sample, boundaries, resets, no cross-tick
gradient."""
import pytest
import torch

from remem_vla_ros.model.memory import MemoryConfig, RecurrentMemory

D, K = 8, 3


def make(levels='dual', propagation='ema_state', bf=0.3, bc=0.6, n=4):
    torch.manual_seed(0)
    return RecurrentMemory(MemoryConfig(width=D, num_queries=n, levels=levels,
                                        propagation=propagation, frame_beta=bf, chunk_beta=bc,
                                        chunk_interval=K))


def fake_backbone(frame_q, chunk_q, t):
    """Outputs that depend on the queries and on the tick, like a backbone seeing a new frame."""
    return torch.tanh(frame_q * 1.5 + t), torch.tanh(chunk_q * 0.5 - t)


def reference(memory, ticks):
    """The paper's equations written out directly for one sample (no batching, no masks)."""
    c = memory.config
    base_f, base_c = memory.frame_base.detach(), memory.chunk_base.detach()
    q_f, q_c = base_f.clone(), base_c.clone()
    captured = None
    fed = []
    for t in range(ticks):
        if t > 0 and t % c.chunk_interval == 0:
            previous = q_c if c.propagation == 'ema_state' else base_c
            q_c = c.chunk_beta * captured + (1 - c.chunk_beta) * previous
        fed.append((q_f.clone(), q_c.clone()))
        out_f, out_c = fake_backbone(q_f[None], q_c[None], t)
        if t % c.chunk_interval == 0:
            captured = out_c[0]
        previous = q_f if c.propagation == 'ema_state' else base_f
        q_f = c.frame_beta * out_f[0] + (1 - c.frame_beta) * previous
    return fed


def stream(memory, ticks, batch=1):
    state = memory.initial_state(batch)
    fed = []
    for t in range(ticks):
        queries = memory.queries(state)
        fed.append(tuple(q.detach().clone() for q in queries))
        state = memory.advance(state, queries, fake_backbone(*queries, t))
    return fed, state


@pytest.mark.parametrize('propagation', ['ema_state', 'ema_anchor'])
def test_queries_follow_the_papers_equations(propagation):
    memory = make(propagation=propagation)
    expected = reference(memory, 10)
    got, _ = stream(memory, 10)
    for t, ((ef, ec), (gf, gc)) in enumerate(zip(expected, got)):
        torch.testing.assert_close(gf[0], ef, msg=f'frame at t={t}')
        torch.testing.assert_close(gc[0], ec, msg=f'chunk at t={t}')


@pytest.mark.parametrize('propagation', ['ema_state', 'ema_anchor'])
def test_chunk_memory_changes_only_at_boundaries(propagation):
    memory = make(propagation=propagation)
    fed, _ = stream(memory, 10)
    for t in range(1, 10):
        changed = not torch.equal(fed[t][1], fed[t - 1][1])
        assert changed == (t % K == 0), t
    # Every frame-level query changes every tick.
    assert all(not torch.equal(fed[t][0], fed[t - 1][0]) for t in range(1, 10))


def test_chunk_update_uses_the_previous_boundarys_output():
    memory = make(propagation='ema_anchor', bc=1.0)
    fed, _ = stream(memory, 7)
    # With b_c = 1 the chunk queries at t = 3 and 6 are exactly Qt_c(0) and Qt_c(3).
    _, out_c0 = fake_backbone(fed[0][0], fed[0][1], 0)
    _, out_c3 = fake_backbone(fed[3][0], fed[3][1], 3)
    torch.testing.assert_close(fed[3][1], out_c0)
    torch.testing.assert_close(fed[6][1], out_c3)


def test_samples_at_different_steps_share_a_batch():
    memory = make()
    alone, _ = stream(memory, 8)
    # Sample 1 starts 3 ticks later (reset at tick 3), as a slot taking a new episode does.
    state = memory.initial_state(2)
    late = []
    for t in range(11):
        if t == 3:
            state = memory.reset(state, torch.tensor([False, True]))
        queries = memory.queries(state)
        if t >= 3:
            late.append(queries[0][1].detach().clone())
        outputs = fake_backbone(*queries, state.step.view(-1, 1, 1).float())
        state = memory.advance(state, queries, outputs)
    for t in range(8):
        torch.testing.assert_close(late[t], alone[t][0][0])


def test_reset_touches_exactly_the_reset_samples():
    memory = make()
    _, state = stream(memory, 5, batch=3)
    after = memory.reset(state, torch.tensor([False, True, False]))
    fresh = memory.initial_state(1)
    for field in ('step', 'frame', 'chunk', 'chunk_capture'):
        a, s, f = getattr(after, field), getattr(state, field), getattr(fresh, field)
        torch.testing.assert_close(a[1], f[0])
        torch.testing.assert_close(a[[0, 2]], s[[0, 2]])
    # The reset sample's next queries are the base queries again.
    frame_q, chunk_q = memory.queries(after)
    torch.testing.assert_close(frame_q[1], memory.frame_base)
    torch.testing.assert_close(chunk_q[1], memory.chunk_base)


def test_no_gradient_crosses_a_tick():
    memory = make()
    writer = torch.nn.Linear(D, D)     # stands in for everything learnable that writes Qt
    state = memory.initial_state(1)
    queries = memory.queries(state)
    outputs = tuple(writer(q) for q in queries)
    state = memory.advance(state, queries, outputs)
    assert not any(t.requires_grad for t in (state.frame, state.chunk, state.chunk_capture))
    # Tick 1: its loss reaches nothing of tick 0. With ema_state the fed frame queries are the
    # detached state, so the base frame queries get a zero gradient; the chunk queries are
    # still the base ones (t < k), so those do get one.
    frame_q, chunk_q = memory.queries(state)
    (frame_q.sum() + chunk_q.sum()).backward()
    assert writer.weight.grad is None and writer.bias.grad is None
    assert torch.count_nonzero(memory.frame_base.grad) == 0
    torch.testing.assert_close(memory.chunk_base.grad, torch.ones_like(memory.chunk_base))


def test_level_none_keeps_plain_learnable_queries():
    memory = make(levels='none')
    fed, _ = stream(memory, 5)
    assert memory.config.num_frame + memory.config.num_chunk == 4
    for frame_q, _ in fed:
        torch.testing.assert_close(frame_q[0], memory.frame_base.detach())


@pytest.mark.parametrize('levels,frame,chunk', [('dual', 64, 64), ('frame', 128, 0),
                                                ('chunk', 0, 128), ('none', 128, 0)])
def test_total_memory_queries_are_constant_across_levels(levels, frame, chunk):
    config = MemoryConfig(width=16, num_queries=128, levels=levels)
    assert (config.num_frame, config.num_chunk) == (frame, chunk)


@pytest.mark.parametrize('bad', [dict(levels='triple'), dict(propagation='ema'),
                                 dict(frame_beta=1.5), dict(chunk_interval=0)])
def test_invalid_config_names_the_field(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        MemoryConfig(width=8, **bad)
