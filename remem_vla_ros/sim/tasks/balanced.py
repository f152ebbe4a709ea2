# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Episode seeds that take turns over the answers memory must give.

A task's answer is what its expert decides from memory (spatial: the pad the block goes back
to). Consecutive seeds draw the answers unevenly: seeds 0-39 start the spatial block 19 times
on the right pad, 11 on the middle and 10 on the left, so a policy trained on them sees the
common answer most (on spatial, evening this out did not change the success rate: BENCHMARKS.md,
"twelfth attempt"). A demo of three consecutive seeds can even show one answer three times
(200000-200002 all start on the middle pad). Balanced seeds give every answer its turn.
"""
from __future__ import annotations

import warnings
from typing import Any

SEED_WINDOW = 100     # seeds looked at from ``first`` on, at the least


def balanced_seeds(task: str, episodes: int, first: int = 0,
                   window: int = SEED_WINDOW, options: dict[str, Any] | None = None
                   ) -> list[int]:
    """``episodes`` distinct seeds from ``first`` on that take turns over the task's answers,
    in the order the answers first appear; each answer's seeds in increasing order.

    ``options`` are the task options the episodes will be played with (make_episode): the
    answers are read with them, since an option can change what a seed draws. Options that
    leave one answer only (visual ``cue=red``) are refused: there is nothing to balance.

    It looks at max(window, 3 * episodes) seeds. An answer drawn less than a third as often
    as an even share runs out there, and then the others fill its turns (with a
    ``UserWarning`` that says so: the seeds are not balanced then). A task whose answers
    rarely repeat (a release time) gets consecutive seeds.
    """
    from remem_vla_ros.sim.tasks import answer_label, make_episode

    if episodes < 0:
        raise ValueError(f'episodes must be >= 0, got {episodes}')
    groups: dict[str, list[int]] = {}
    for seed in range(first, first + max(window, 3 * episodes)):
        info = make_episode(task, seed, **(options or {})).info
        groups.setdefault(answer_label(task, info), []).append(seed)
    if len(groups) == 1 and episodes > 1:
        raise ValueError(f'the options {options} give every {task} episode the answer '
                         f'{next(iter(groups))}: there are no answers to balance')
    picked: list[int] = []
    queues = [list(seeds) for seeds in groups.values()]
    while len(picked) < episodes:
        for queue in queues:
            if queue and len(picked) < episodes:
                picked.append(queue.pop(0))
    counts = {answer: len(set(seeds) & set(picked)) for answer, seeds in groups.items()}
    # Answers that repeat (fewer than one per episode) should each get an even share.
    if len(groups) < episodes and max(counts.values()) - min(counts.values()) > 1:
        short = {a: n for a, n in counts.items() if n < episodes // len(groups)}
        warnings.warn(f'balanced_seeds({task!r}, {episodes}): not balanced, the seeds of '
                      f'{", ".join(f"{a} ({n})" for a, n in short.items())} ran out in the '
                      f'{max(window, 3 * episodes)} looked at from {first}', stacklevel=2)
    return picked
