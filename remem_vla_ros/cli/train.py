# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``remem-vla train`` / ``ros2 run remem_vla_ros train``; also the torchrun entry point:
``torchrun --nproc_per_node=N -m remem_vla_ros.cli.train --config ... key=value ...``."""
from __future__ import annotations

import argparse
import logging
import sys

DESCRIPTION = '''\
Train ReMem-VLA on a LeRobot v3.0 dataset with slot streaming: batch_size slots each walk one
episode frame by frame, in order; a slot's memory is reset when it starts a new episode.
Checkpoints (model + exact training state) go to OUT/checkpoints/step-N, metrics to
OUT/metrics.jsonl, curves to OUT/curves.png, and OUT itself ends up a loadable checkpoint.
'''
EPILOG = '''\
overrides (key=value, any field of the preset; model.* overrides the model preset):
  dataset=DIR out=DIR steps=N batch_size=N lr=5e-5 resume=true val_episodes=4
  model.memory.levels=frame model.memory.propagation=ema_anchor model.image_head.enabled=false
  start_slots=4 start_frames=10   extra slots that walk only episodes' first frames
  keyframe_weight=10              action-loss weight where the arm rests before a move
  keyframe_follow=15              ... and on the first 15 frames of that move
  stagger_slots=false             all slots start their first episode together (default: slot i
                                  first walks a lead-in of i/B of an episode, so the slots' phases
                                  stay spread over episodes of one length)
  resume=true steps=32000         go on from OUT's newest checkpoint to step 32000: the cosine
                                  is stretched over the new steps, so the rate jumps back up
                                  (the log says from what to what); steps below the checkpoint's
                                  step are refused
  init=DIR                        fine-tune: start from the weights of checkpoint DIR (same
                                  model config; fresh optimizer, schedule and stream)
  policy_action_weight=0          action-loss weight of frames the policy drove (takeover demos,
                                  is_expert_action false): 0 (default) learns the expert's
                                  actions alone, as HG-DAgger; 1 learns the policy's own too
  replay_frames=1536              the slots only walk (carry memory); the loss reads frames drawn
                                  from a ring of the last N walked, each with its exact memory
  model.use_state=true model.action_frame=relative   the head models chunk minus joint state

examples:
  remem-vla train --config config/train/tiny.yaml dataset=ds out=runs/tiny steps=2000
  remem-vla train --config config/train/tiny.yaml dataset=ds out=runs/tiny resume=true
  torchrun --nproc_per_node=8 -m remem_vla_ros.cli.train --config config/train/qwen3vl-2b.yaml \\
      dataset=ds out=runs/2b
'''


def build_parser(prog: str = 'train') -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', metavar='YAML', help='training preset (config/train/*.yaml)')
    p.add_argument('overrides', nargs='*', metavar='KEY=VALUE', help='preset overrides')
    return p


def main(argv: list[str] | None = None, prog: str = 'train') -> int:
    args = build_parser(prog).parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    from remem_vla_ros.training.config import TrainConfigError, load_train_config
    try:
        config = load_train_config(args.config, args.overrides)
    except TrainConfigError as error:
        print(f'{prog}: error: {error}', file=sys.stderr)
        return 1
    from remem_vla_ros.training.trainer import Trainer, TrainError
    try:
        out = Trainer(config).fit()
    except TrainError as error:
        print(f'{prog}: error: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'{prog}: interrupted; resume with resume=true', file=sys.stderr)
        return 130
    print(f'{prog}: done, checkpoint in {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
