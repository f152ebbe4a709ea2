# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Run by test_distributed.py under torchrun: a few trainer steps, then what each rank saw.

argv: RESULT_DIR STEPS key=value...   Writes RESULT_DIR/rank-<r>.json.
"""
import json
import os
import sys

import torch

from remem_vla_ros.training.config import load_train_config
from remem_vla_ros.training.trainer import Trainer


def main() -> None:
    result_dir, steps, overrides = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    trainer = Trainer(load_train_config('config/train/tiny.yaml', overrides))
    starts, checksums, first_grad = [], [], None
    for _ in range(steps):
        trainer.train_step()
        batch = trainer.last_batch
        starts += [int(e) for e, r in zip(batch['episode'], batch['reset']) if r]
        if first_grad is None:
            first_grad = trainer.policy.action_queries.grad.flatten()[:8].tolist()
        checksums.append(float(sum(p.double().sum() for p in trainer.params)))
    rank = int(os.environ['RANK'])
    with open(os.path.join(result_dir, f'rank-{rank}.json'), 'w') as f:
        json.dump({'starts': starts, 'checksums': checksums, 'grad': first_grad,
                   'queue0': trainer.stream._queue(0), 'world': trainer.world.size}, f)
    trainer.stream.close()
    torch.distributed.destroy_process_group()


if __name__ == '__main__':
    main()
