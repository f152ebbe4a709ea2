# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run remem_vla_ros bag2dataset`` / ``remem-vla bag2dataset``: bags -> LeRobot v3.0."""
from __future__ import annotations

import argparse
import logging
import os
import sys

DESCRIPTION = '''\
Convert rosbag2 teleoperation recordings (MCAP or sqlite3; bag directories, .mcap/.db3 files,
or folders of them) into one LeRobot v3.0 dataset, resampled at --fps on the policy's frame
clock. One bag is one episode, or several when a profile sets episode_marker_topic.

Per grid time every stream contributes its latest message at or before it, at most max_age_s
old (profile); stale stretches are cut (longest fresh stretch kept), drop the episode, or fail
(profile on_stale), and are always reported. observation.state = 6 joints (profile order) +
binary gripper; action at t = state at t+1. Images: centre-cropped square, resized to
image_size, stored JPEG q95 (or PNG) inside the parquet.

HG-DAgger takeovers: a bag with std_msgs/Bool on /intervention (profile intervention_topic;
True while the expert or teleoperator drives, False while the policy does) marks each frame in
the is_expert_action column (the last value at or before it; False before the first). A bag
without the topic is a plain demo, all expert. Training gives the policy's frames no action
loss (train policy_action_weight); the summary counts them per episode.

The output appears only when complete (written beside it as DIR.partial-*, then renamed).
'''
EPILOG = '''\
examples:
  bag2dataset ~/demos/ --out ~/datasets/put_back --instruction "put the block back"
  bag2dataset run1.mcap run2.db3 --out ds --camera wrist=/cam_wrist/image_raw/compressed
  bag2dataset new_demos/ --out ds --append
  bag2dataset --check ds

exit status: 0 done; 1 an error, or with --keep-going some bags failed (the dataset holds the
others and the summary names the failures); 2 bad command line.
'''


def build_parser(prog: str = 'bag2dataset') -> argparse.ArgumentParser:
    from remem_vla_ros.bag.profile import IMAGE_FORMATS, STALE_POLICIES, TIME_SOURCES
    p = argparse.ArgumentParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('bags', nargs='*', metavar='BAG', help='bag directories, .mcap/.db3 files, '
                   'or folders holding them')
    p.add_argument('--out', metavar='DIR', help='dataset directory to create')
    p.add_argument('--check', metavar='DIR', help='validate an existing dataset and exit')
    p.add_argument('--profile', metavar='YAML', help='rig profile (default: UR5 + Robotiq '
                   '2F-85 + two RealSense, config/bag2dataset/ur5_robotiq_realsense.yaml)')
    p.add_argument('--fps', type=float, help='frame clock, Hz (default 10 = the policy rate)')
    p.add_argument('--instruction', metavar='TEXT', help='task instruction for every episode '
                   '(else: a sidecar instruction.txt, the instruction topic, the profile)')
    p.add_argument('--camera', action='append', default=[], metavar='NAME=TOPIC',
                   help='camera topic (repeatable); replaces the profile\'s cameras')
    p.add_argument('--joint-states', metavar='TOPIC', help='JointState topic')
    p.add_argument('--gripper-joint', metavar='NAME', help='gripper joint in joint states')
    p.add_argument('--gripper-topic', metavar='TOPIC', help='gripper command topic '
                   '(Float64MultiArray/Float64) instead of a joint')
    p.add_argument('--image-size', type=int, help='square output side, px (default 256)')
    p.add_argument('--image-format', choices=IMAGE_FORMATS, help='stored encoding')
    p.add_argument('--time-source', choices=TIME_SOURCES, help='message time: '
                   'header stamp (default) or bag receive time')
    p.add_argument('--on-stale', choices=STALE_POLICIES, help='stale stretches')
    p.add_argument('--keep-going', action='store_true', help='convert the other bags when '
                   'one fails, and list failures in the summary')
    p.add_argument('--append', action='store_true', help='add episodes to an existing --out')
    p.add_argument('--workers', type=int, default=min(4, os.cpu_count() or 1),
                   help='parallel bag conversions (default min(4, cores))')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    return p


def _overrides(args: argparse.Namespace) -> dict:
    o = {}
    if args.camera:
        cams = {}
        for item in args.camera:
            name, sep, topic = item.partition('=')
            if not sep or not name or not topic:
                raise ValueError(f'--camera {item!r}: expected NAME=TOPIC, e.g. '
                                 f'wrist=/wrist_camera/color/image_raw')
            cams[name] = {'topic': topic}
        o['cameras'] = cams
    for attr, key in (('fps', 'fps'), ('instruction', 'instruction'),
                      ('joint_states', 'joint_states_topic'), ('image_size', 'image_size'),
                      ('image_format', 'image_format'), ('time_source', 'time_source'),
                      ('on_stale', 'on_stale')):
        if getattr(args, attr) is not None:
            o[key] = getattr(args, attr)
    if args.gripper_joint:
        o['gripper'] = {'joint': args.gripper_joint, 'command_topic': None}
    if args.gripper_topic:
        o['gripper'] = {'joint': None, 'command_topic': args.gripper_topic,
                        'threshold': 0.5, 'hysteresis': 0.0}
    return o


def main(argv: list[str] | None = None, prog: str = 'bag2dataset') -> int:
    args = build_parser(prog).parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    from remem_vla_ros.bag.converter import convert
    from remem_vla_ros.bag.profile import ProfileError, load_profile
    from remem_vla_ros.bag.reading import BagError
    from remem_vla_ros.data.check import check_dataset
    from remem_vla_ros.data.lerobot import DatasetError

    if args.check:
        problems = check_dataset(args.check)
        for line in problems:
            print(f'{args.check}: {line}', file=sys.stderr)
        print(f'{args.check}: {"valid" if not problems else f"{len(problems)} problem(s)"}')
        return 1 if problems else 0
    if not args.bags or not args.out:
        print(f'{prog}: error: give BAG... and --out DIR (or --check DIR)', file=sys.stderr)
        return 2
    try:
        profile = load_profile(args.profile, _overrides(args))
        summary = convert(args.bags, args.out, profile, instruction=args.instruction,
                          keep_going=args.keep_going, workers=args.workers, append=args.append,
                          progress=not args.no_progress)
    except (ProfileError, BagError, DatasetError, ValueError) as error:
        print(f'{prog}: error: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'{prog}: interrupted; nothing was written to {args.out}', file=sys.stderr)
        return 130
    for line in summary.lines():
        print(line)
    return 1 if summary.failures else 0


if __name__ == '__main__':
    sys.exit(main())
