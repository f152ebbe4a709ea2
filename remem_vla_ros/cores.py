# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The CPU cores this process may use, and work run side by side on them in processes.

Why each process gets a share of the cores and not torch's default: two torch processes on 2
cores, each on torch's default 2 threads, ran a training step 16 times slower than on one each
(BENCHMARKS.md, forty-first and forty-fifth attempts). ``remem-vla eval --jobs`` (episodes)
and ``remem-vla ablation --jobs`` (variants) both go through ``side_by_side``.
"""
from __future__ import annotations

import os
from typing import Any, Callable, Hashable, Sequence


def cores() -> int:
    """The cores this process may run on (its affinity, not the machine's count)."""
    return len(os.sched_getaffinity(0))


def threads_per_job(jobs: int) -> int:
    """Torch threads for one of ``jobs`` processes run side by side."""
    return max(1, cores() // jobs)


def _start_process(threads: int, initializer: Callable[..., Any] | None,
                   initargs: tuple) -> None:
    import torch
    torch.set_num_threads(threads)
    if initializer is not None:
        initializer(*initargs)


def side_by_side(jobs: int, function: Callable[[Any], Any], items: Sequence[Hashable],
                 done: Callable[[Any, Any], Any] | None = None,
                 initializer: Callable[..., Any] | None = None, initargs: tuple = ()
                 ) -> list[Any]:
    """``function(item)`` for every item in ``jobs`` processes, each on its share of the cores
    and set up once by ``initializer(*initargs)``; ``done(item, result)`` here as each one
    finishes. Processes are spawned, not forked: a forked torch can deadlock. ``function``
    and ``initializer`` must be module-level (they are pickled by name).

    :return: the results in the items' order. The first failure cancels the items not started
        yet (running ones finish) and is raised.
    """
    import multiprocessing
    from concurrent.futures import as_completed, ProcessPoolExecutor

    results: dict[Hashable, Any] = {}
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context('spawn'),
                             initializer=_start_process,
                             initargs=(threads_per_job(jobs), initializer, initargs)) as pool:
        futures = {pool.submit(function, item): item for item in items}
        for future in as_completed(futures):
            item = futures[future]
            try:
                results[item] = future.result()
            except BaseException:
                for other in futures:
                    other.cancel()
                raise
            if done is not None:
                done(item, results[item])
    return [results[item] for item in items]
