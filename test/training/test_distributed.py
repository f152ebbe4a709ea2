# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Two CPU processes under torchrun (DDP over gloo on loopback): gradients agree, every rank
keeps identical weights, and no episode is seen by two ranks in one pass."""
import json
import os
import subprocess
import sys
from pathlib import Path

from fake_dataset import write_dataset
from test_trainer import SMALL_MODEL

HERE = Path(__file__).resolve().parent


def test_two_processes_agree_and_split_the_episodes(tmp_path):
    dataset = write_dataset(tmp_path / 'ds')              # 6 episodes: 3 per rank
    env = dict(os.environ, GLOO_SOCKET_IFNAME='lo', MASTER_ADDR='127.0.0.1',
               PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get('PYTHONPATH', '')]),
               OMP_NUM_THREADS='1')
    command = [sys.executable, '-m', 'torch.distributed.run', '--standalone',
               '--nproc_per_node=2', str(HERE / 'ddp_worker.py'), str(tmp_path), '40',
               f'dataset={dataset}', f'out={tmp_path / "run"}', 'batch_size=2', 'steps=40',
               'progress=false', 'device=cpu', 'prefetch_workers=1', *SMALL_MODEL]
    result = subprocess.run(command, env=env, cwd=HERE.parents[1], capture_output=True,
                            text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    ranks = [json.loads((tmp_path / f'rank-{r}.json').read_text()) for r in range(2)]
    assert all(r['world'] == 2 for r in ranks)
    # All-reduced gradients: the same on both ranks, so the weights never diverge.
    assert ranks[0]['grad'] == ranks[1]['grad']
    assert ranks[0]['checksums'] == ranks[1]['checksums']
    # Pass 0: disjoint shares that together are every episode, each started once.
    shares = [set(r['queue0']) for r in ranks]
    assert not shares[0] & shares[1] and shares[0] | shares[1] == set(range(6))
    for r, share in zip(ranks, shares):
        assert sorted(r['starts'][:len(share)]) == sorted(share)
